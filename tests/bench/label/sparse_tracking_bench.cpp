// sparse_tracking_bench [--sizes WxHxD,...] [--brainbow-sizes WxHxD,...] [--out file.json]
// Tracking whose memory follows the labelled voxels (issue #9 p5) against whole label volumes, on
// the four-timepoint event series (tests/reference/label/tracking_series.hpp: every tracking
// event, most 32³ bricks empty), with two labellers:
//   threshold (--sizes): the same labels on both sides, so the trackers alone are compared;
//     dense:  threshold_mask + connected_components per timepoint, then Tracker::add_timepoint;
//     sparse: threshold components (sparse IDs), then SparseTracker (track_sparse);
//   Synthetic Brainbow, tracking preset, CPU engine (--brainbow-sizes): what the live service does;
//     dense:  run_brainbow_cpu on the whole volume (the render thread's whole tracking job), Tracker;
//     sparse: tiled_brainbow_labeller (64³ tile cores, halo 4: the CPU twin of the render thread's
//             tiles for a streamed or over-budget channel), then track_sparse.
// Each mode runs in a child process that makes each timepoint's channel when it is labelled, so
// the child's peak RSS (getrusage) is what the mode needs; also seconds per timepoint (labelling
// and tracking), the tracker's own bytes, the tracks, and (threshold) whether both gave the same
// tracks CSV. Brainbow's whole and tiled IDs differ (tiles see only their halo), so its rows give
// the track and event counts instead.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "label/brainbow.hpp"
#include "label/components.hpp"
#include "label/sparse_tracking.hpp"
#include "label/tracking.hpp"
#include "tracking_series.hpp"

using namespace fluocast;
using namespace fluocast::label;
using Clock = std::chrono::steady_clock;

namespace {

constexpr float kThreshold = 0.1f;
constexpr int kTimepoints = reference::kEventSeriesTimepoints;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string dims_text(glm::ivec3 d) { return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z); }

struct ModeResult {
  bool ok = false;
  double label_s = 0.0;   // per timepoint, mean
  double track_s = 0.0;   // per timepoint, mean
  double tracker_bytes = 0.0;  // the tracker's own peak (dense: three label volumes)
  double kept_label_bytes = 0.0;  // what a live set keeps to show every timepoint
  std::uint64_t csv_hash = 0;
  std::size_t tracks = 0;
  std::size_t events = 0;
  long peak_rss_kib = 0;
};

enum class Labeller { kThreshold, kBrainbow };

BrainbowParams brainbow_params() {
  BrainbowParams p;
  p.seed = 3;
  p.passes = tracking_passes();
  return p;
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

ModeResult run_dense(glm::ivec3 dims, Labeller labeller) {
  ModeResult r;
  Tracker tracker;
  std::vector<LabelVolume> kept;
  for (int t = 0; t < kTimepoints; ++t) {
    auto t0 = Clock::now();
    LabelVolume labels;
    {
      const core::Volume channel = reference::event_series_timepoint(dims, t);
      t0 = Clock::now();
      if (labeller == Labeller::kBrainbow) {
        auto labelled = run_brainbow_cpu(channel, brainbow_params());
        if (!labelled) return r;
        labels = std::move(*labelled);
      } else {
        auto mask = threshold_mask(channel, kThreshold);
        if (!mask) return r;
        auto components = connected_components(*mask, Connectivity::k26);
        if (!components) return r;
        labels = std::move(*components);
      }
    }
    r.label_s += seconds_since(t0);
    const auto t1 = Clock::now();
    auto renamed = tracker.add_timepoint(labels);
    if (!renamed) return r;
    r.track_s += seconds_since(t1);
    // As the live dense job, keep every renamed timepoint (LiveLabelResult::labels) to show any.
    r.kept_label_bytes += static_cast<double>(renamed->ids.size() * sizeof(std::uint32_t));
    kept.push_back(std::move(*renamed));
  }
  const double volume_bytes = static_cast<double>(dims.x) * dims.y * dims.z * sizeof(std::uint32_t);
  r.tracker_bytes = 3.0 * volume_bytes;  // input, previous (renamed) and the renamed output
  r.label_s /= kTimepoints;
  r.track_s /= kTimepoints;
  r.csv_hash = fnv1a(tracks_csv(tracker.points()) + track_events_csv(tracker.events()));
  r.tracks = tracker.tracks().size();
  r.events = tracker.events().size();
  r.ok = true;
  return r;
}

ModeResult run_sparse(glm::ivec3 dims, Labeller kind) {
  ModeResult r;
  double labelling = 0.0;
  TiledBrainbowOptions tiles;
  tiles.tile_core = 64;
  const SparseLabeller labeller = kind == Labeller::kBrainbow ? tiled_brainbow_labeller(brainbow_params(), tiles)
                                                              : reference::threshold_labeller(kThreshold);
  const SparseLabeller timed = [&](const std::shared_ptr<const core::Volume>& channel,
                                   const std::function<bool(double)>& progress) {
    const auto t0 = Clock::now();
    auto out = labeller(channel, progress);
    labelling += seconds_since(t0);
    return out;
  };
  double generating = 0.0;
  const ChannelAt channel_at = [&](int t) -> core::Result<std::shared_ptr<const core::Volume>> {
    const auto t0 = Clock::now();
    auto v = std::make_shared<const core::Volume>(reference::event_series_timepoint(dims, t));
    generating += seconds_since(t0);
    return v;
  };
  const auto t0 = Clock::now();
  auto tracked = track_sparse(channel_at, 0, kTimepoints - 1, timed);
  const double total = seconds_since(t0);
  if (!tracked) {
    std::fprintf(stderr, "sparse: %s\n", tracked.error().message.c_str());
    return r;
  }
  r.label_s = labelling / kTimepoints;
  r.track_s = (total - labelling - generating) / kTimepoints;
  r.tracker_bytes = static_cast<double>(tracked->peak_tracker_bytes);
  r.kept_label_bytes = static_cast<double>(tracked->label_bytes);
  r.csv_hash = fnv1a(tracks_csv(tracked->points) + track_events_csv(tracked->events));
  r.tracks = tracked->tracks.size();
  r.events = tracked->events.size();
  r.ok = true;
  return r;
}

// Runs one mode in a child so its peak RSS is its own.
ModeResult in_child(bool sparse, Labeller labeller, glm::ivec3 dims) {
  int fds[2];
  ModeResult r;
  if (pipe(fds) != 0) return r;
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    const ModeResult got = sparse ? run_sparse(dims, labeller) : run_dense(dims, labeller);
    if (write(fds[1], &got, sizeof got) != static_cast<ssize_t>(sizeof got)) _exit(2);
    _exit(got.ok ? 0 : 1);
  }
  close(fds[1]);
  const ssize_t n = read(fds[0], &r, sizeof r);
  close(fds[0]);
  int status = 0;
  rusage usage{};
  wait4(pid, &status, 0, &usage);
  if (n != static_cast<ssize_t>(sizeof r)) r.ok = false;
  r.peak_rss_kib = usage.ru_maxrss;
  return r;
}

std::string mode_json(const ModeResult& r) {
  char line[400];
  std::snprintf(line, sizeof line,
                "{\"ok\": %s, \"label_s_per_timepoint\": %.4f, \"track_s_per_timepoint\": %.4f, \"tracker_peak_mib\": %.2f, "
                "\"kept_labels_mib\": %.2f, \"peak_rss_mib\": %.1f, \"tracks\": %zu, \"events\": %zu}",
                r.ok ? "true" : "false", r.label_s, r.track_s, r.tracker_bytes / 1048576.0, r.kept_label_bytes / 1048576.0,
                static_cast<double>(r.peak_rss_kib) / 1024.0, r.tracks, r.events);
  return line;
}

bool parse_sizes(const char* text, std::vector<glm::ivec3>& sizes) {
  sizes.clear();
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    glm::ivec3 d;
    if (std::sscanf(item.c_str(), "%dx%dx%d", &d.x, &d.y, &d.z) != 3 || d.x < 48 || d.y < 48 || d.z < 16) {
      std::fprintf(stderr, "bad size %s (at least 48x48x16)\n", item.c_str());
      return false;
    }
    sizes.push_back(d);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<glm::ivec3> sizes = {{128, 128, 32}, {256, 256, 64}};
  std::vector<glm::ivec3> brainbow_sizes = {{128, 128, 32}, {256, 256, 64}};
  std::string out_path = "sparse_tracking_bench.json";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--sizes" && i + 1 < argc) {
      if (!parse_sizes(argv[++i], sizes)) return 2;
    } else if (a == "--brainbow-sizes" && i + 1 < argc) {
      if (!parse_sizes(argv[++i], brainbow_sizes)) return 2;
    } else if (a == "--out" && i + 1 < argc) {
      out_path = argv[++i];
    } else {
      std::fprintf(stderr, "usage: sparse_tracking_bench [--sizes WxHxD,...] [--brainbow-sizes WxHxD,...] [--out file.json]\n");
      return 2;
    }
  }
  std::ostringstream json;
  json << "{\n  \"series\": \"event series, " << kTimepoints
       << " timepoints (move, split, merge, birth, death), u8\",\n  \"runs\": [\n";
  bool all_ok = true;
  bool first_row = true;
  const auto row = [&](Labeller labeller, glm::ivec3 dims) {
    const ModeResult dense = in_child(false, labeller, dims);
    const ModeResult sparse = in_child(true, labeller, dims);
    const bool threshold = labeller == Labeller::kThreshold;
    // Equal labels give equal tracks; Brainbow's whole and tiled runs only tell the same story.
    const bool agree = dense.ok && sparse.ok &&
                       (threshold ? dense.csv_hash == sparse.csv_hash : dense.events == sparse.events);
    all_ok = all_ok && agree;
    json << (first_row ? "" : ",\n") << "    {\"labeller\": \""
         << (threshold ? "threshold components at 0.1" : "Brainbow, tracking preset, CPU; sparse: 64^3 tiles")
         << "\", \"dims\": \"" << dims_text(dims) << "\", \"" << (threshold ? "same_tracks" : "same_event_count")
         << "\": " << (agree ? "true" : "false") << ",\n     \"dense\": " << mode_json(dense)
         << ",\n     \"sparse\": " << mode_json(sparse) << "}";
    first_row = false;
  };
  for (const glm::ivec3 dims : sizes) row(Labeller::kThreshold, dims);
  for (const glm::ivec3 dims : brainbow_sizes) row(Labeller::kBrainbow, dims);
  json << "\n  ]\n}\n";
  std::ofstream(out_path) << json.str();
  std::printf("%s", json.str().c_str());
  return all_ok ? 0 : 1;
}
