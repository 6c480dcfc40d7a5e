// `fluocast track`: Brainbow labels per timepoint of one channel, matched between consecutive
// timepoints by maximum-weight bipartite matching of their overlaps (issue #8 items 5-6). Writes
// the tracks CSV (track_id,t,x_um,y_um,z_um,voxels) and optionally the births/deaths/splits/merges.
// Parsing is label::parse_track_command; this file wires I/O.
#include <chrono>
#include <cstdio>
#include <ostream>
#include <set>
#include <string>

#include "app/batch_support.hpp"
#include "app/commands.hpp"
#include "io/open_dataset.hpp"
#include "label/batch.hpp"

namespace fluocast::app {

namespace {

constexpr const char* kTrackUsage =
    "usage: fluocast track --dataset PATH --channel K --out tracks.csv [options]\n"
    "Labels every timepoint with Synthetic Brainbow and links the labels through time (maximum-\n"
    "weight matching of overlaps), so a cell keeps its track ID. Time series: one file per timepoint\n"
    "in a folder (names numbered by _T1, _T2, ...) or a multi-timepoint file.\n"
    "  --dataset PATH         a microscopy file or folder\n"
    "  --channel K            channel to track (required)\n"
    "  --first T              first timepoint (default 0)\n"
    "  --last T               last timepoint (default: the dataset's last)\n"
    "  --min-overlap N        overlaps of fewer voxels do not link (default 1)\n"
    "  --seed S               random seed of the labeling (default 1)\n"
    "  --threshold R          normalized intensity below which voxels are background (default 0.1)\n"
    "  --preset thesis|cells|tracking  merge passes (default tracking: whole cells, solid or dim;\n"
    "                         cells = Fig. 5.14 as printed, thesis = Fig. 5.7)\n"
    "  --pass SPEC            one merge pass, repeatable, replaces the preset (see fluocast brainbow --help)\n"
    "  --cpu                  use the CPU engine instead of the GPU\n"
    "  --events-csv FILE      also write births, deaths, splits and merges as CSV\n"
    "  --out FILE             tracks CSV: track_id,t,x_um,y_um,z_um,voxels (written atomically)\n"
    "exit status: 0 done, 1 bad input or failure, 2 usage error\n";

}  // namespace

int run_track(Args args, std::ostream& out, std::ostream& err) {
  if (wants_help(args)) {
    out << kTrackUsage;
    return 0;
  }
  auto command = label::parse_track_command(args);
  if (!command) {
    err << "fluocast track: " << command.error().message << " (see fluocast track --help)\n";
    return 2;
  }
  const auto started = std::chrono::steady_clock::now();
  auto dataset = io::open_dataset(command->dataset);
  if (!dataset) {
    err << "fluocast track: " << dataset.error().message << "\n";
    return 1;
  }
  core::Result<HeadlessGl> gl = HeadlessGl{};
  if (!command->cpu) {
    gl = create_headless_gl();
    if (!gl) {
      err << "fluocast track: " << gl.error().message << " (--cpu runs without a GPU)\n";
      return 1;
    }
  }
  auto tracks = label::track_dataset(**dataset, command->channel, command->first_timepoint, command->last_timepoint,
                                     command->params, command->track, command->cpu ? nullptr : gl->shaders.get());
  if (!tracks) {
    err << "fluocast track: " << tracks.error().message << "\n";
    return 1;
  }
  if (auto written = write_text_file(command->out, label::tracks_csv(tracks->points)); !written) {
    err << "fluocast track: " << written.error().message << "\n";
    return 1;
  }
  if (!command->events_csv.empty()) {
    if (auto written = write_text_file(command->events_csv, label::track_events_csv(tracks->events)); !written) {
      err << "fluocast track: " << written.error().message << "\n";
      return 1;
    }
  }
  std::set<int> timepoints;
  for (const auto& p : tracks->points) timepoints.insert(static_cast<int>(p.t));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  char line[256];
  std::snprintf(line, sizeof line, "%zu tracks over %zu timepoints, %zu events, matching %s, %s engine, %.2f s\n",
                tracks->tracks.size(), timepoints.size(), tracks->events.size(),
                tracks->optimal ? "optimal" : "greedy (large graph)", command->cpu ? "CPU" : "GPU", seconds);
  out << line;
  return 0;
}

}  // namespace fluocast::app
