// `fluocast segment`: grows a selection from 3D seed points with the paint brush's GPU engine
// (issue #6 item 7) and writes it as an 8-bit TIFF mask (255 = selected) with the dataset's
// dimensions and voxel size. Parsing is segment::parse_segment_command; this file wires I/O.
#include <chrono>
#include <cstdio>
#include <ostream>
#include <string>

#include "app/batch_support.hpp"
#include "app/commands.hpp"
#include "core/scene.hpp"
#include "io/tiff_writer.hpp"
#include "segment/segment_command.hpp"
#include "segment/seed_growth.hpp"

namespace fluocast::app {

namespace {

constexpr const char* kSegmentUsage =
    "usage: fluocast segment --dataset PATH --channel K --seed x,y,z [--seed x,y,z ...] --out mask.tif [options]\n"
    "Grows a selection from seed voxels with the paint brush's diffusion engine (GPU, headless)\n"
    "and writes an 8-bit TIFF mask (255 = selected, 0 elsewhere) with the dataset's dimensions\n"
    "and voxel size. The channel's transfer function is the default (full window, gamma 1).\n"
    "  --dataset PATH         a microscopy file or folder (TIFF, OME-TIFF, LSM, OIB/OIF, NRRD)\n"
    "  --channel K            channel to segment (required)\n"
    "  --timepoint T          timepoint (default 0)\n"
    "  --seed x,y,z           seed voxel (integers, 0-based; repeat for several seeds)\n"
    "  --threshold T          seed threshold tau on the normalized value; growth also slows\n"
    "                         below it (default 0)\n"
    "  --falloff F            value falloff k2^2 of the stopping function (default 0.008;\n"
    "                         0 = hard stop below the threshold)\n"
    "  --edge-falloff F       edge falloff k1^2 on the gradient magnitude (default 0 = off)\n"
    "  --iterations N         diffusion iterations (default 100; growth stops early when settled)\n"
    "  --out FILE             the mask TIFF (written atomically)\n"
    "exit status: 0 done, 1 bad input or failure, 2 usage error\n";

}  // namespace

int run_segment(Args args, std::ostream& out, std::ostream& err) {
  if (wants_help(args)) {
    out << kSegmentUsage;
    return 0;
  }
  auto command = segment::parse_segment_command(args);
  if (!command) {
    err << "fluocast segment: " << command.error().message << " (see fluocast segment --help)\n";
    return 2;
  }
  const auto started = std::chrono::steady_clock::now();
  auto loaded = load_channel(command->dataset, command->channel, command->timepoint);
  if (!loaded) {
    err << "fluocast segment: " << loaded.error().message << "\n";
    return 1;
  }
  auto gl = create_headless_gl();
  if (!gl) {
    err << "fluocast segment: " << gl.error().message << "\n";
    return 1;
  }
  const core::ChannelParams transfer_function;  // default TF: what a fresh session shows
  auto grown = segment::grow_selection_from_seeds(*loaded->volume, transfer_function, command->request, *gl->shaders);
  if (!grown) {
    err << "fluocast segment: " << grown.error().message << "\n";
    return 1;
  }
  core::Volume& mask = grown->mask;
  mask.set_spacing_um(loaded->dataset->info().voxel_size_um);
  if (auto written = io::write_tiff(command->out, mask); !written) {
    err << "fluocast segment: " << written.error().message << "\n";
    return 1;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const auto& stats = grown->result.stats;
  char line[256];
  std::snprintf(line, sizeof line, "selected %llu voxels (%.6g um^3) after %d iterations (%s) in %.2f s\n",
                static_cast<unsigned long long>(stats.selected_voxels), stats.selected_volume_um3,
                grown->result.iterations, grown->result.converged ? "converged" : "not converged", seconds);
  out << line;
  return 0;
}

}  // namespace fluocast::app
