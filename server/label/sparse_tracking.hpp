#pragma once
// Cell tracking whose memory follows the labelled voxels, not the volume (issue #9 p5, SPEC §8):
// each timepoint comes as the IDs of its labelled 32³ bricks (render::HostLabelIds) plus their
// statistics (a ComponentTable). The overlap graph with the previous timepoint is counted brick by
// brick over the bricks labelled in both; TrackLinker (the dense Tracker's linking) renames the
// IDs to track IDs and records the points and events. Between calls the tracker holds only the
// previous timepoint's renamed IDs; what else is kept is the caller's choice (track_sparse keeps
// every renamed timepoint for display, within a bound). On the same labels it gives exactly the
// dense Tracker's tracks, points, events and renamed IDs.
// Plain data, no GL: runs off the strand and off the render thread.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "label/components.hpp"
#include "label/live_result.hpp"
#include "label/tiled_brainbow.hpp"
#include "label/tracking.hpp"
#include "render/host_label_ids.hpp"

namespace fluocast::label {

struct SparseLabels {
  std::shared_ptr<const render::HostLabelIds> ids;  // the channel's dims (sparse or dense form); 0 = background
  ComponentTable table;                             // one entry per nonzero ID of `ids`
};

class SparseTracker {
 public:
  // `max_label_bytes` bounds one renamed timepoint's IDs (kResourceExhausted beyond).
  explicit SparseTracker(TrackParams params = {}, std::size_t max_label_bytes = std::size_t{512} << 20)
      : linker_(params), max_label_bytes_(max_label_bytes) {}
  // Renames the next timepoint's IDs to track IDs: its IDs (sparse form) and its table with track
  // IDs (statistics unchanged, sorted by track ID). Bad input (kInvalidArgument) changes nothing;
  // after kResourceExhausted the tracker is spent.
  core::Result<SparseLabels> add_timepoint(const SparseLabels& labels);

  int timepoints() const { return linker_.timepoints(); }
  const std::vector<Track>& tracks() const { return linker_.tracks(); }
  const std::vector<TrackPoint>& points() const { return linker_.points(); }
  const std::vector<TrackEvent>& events() const { return linker_.events(); }
  bool all_matchings_optimal() const { return linker_.all_matchings_optimal(); }
  // Most bytes one add_timepoint held: the input's and the previous timepoint's IDs, the renamed
  // IDs being built, the overlap counts and the per-ID bookkeeping.
  std::size_t peak_bytes() const { return peak_bytes_; }

 private:
  TrackLinker linker_;
  std::size_t max_label_bytes_;
  std::shared_ptr<const render::HostLabelIds> previous_;  // renamed (track IDs)
  std::vector<std::uint32_t> previous_tracks_;            // sorted
  std::size_t peak_bytes_ = 0;
};

// Labels one timepoint's channel into sparse IDs and their statistics: the labeller of
// track_sparse. `progress` gets the fraction of this timepoint done; false cancels (kCancelled).
// A timepoint without foreground has no labels (every track ends there), not an error.
using SparseLabeller = std::function<core::Result<SparseLabels>(const std::shared_ptr<const core::Volume>& channel,
                                                                const std::function<bool(double)>& progress)>;

// Synthetic Brainbow tile by tile with the CPU engine (tiled_brainbow_cpu): the twin of the render
// thread's labeller (render_thread_labeller, label/live_job.hpp) with the same tiles, for callers
// off the render thread, tests and benchmarks.
SparseLabeller tiled_brainbow_labeller(BrainbowParams params, TiledBrainbowOptions options = {});
// A tiled run's IDs and statistics as one timepoint of track_sparse.
SparseLabels sparse_labels_of(TiledBrainbowResult labelled);
// A timepoint of `dims` without foreground (no labels; its brick table within `max_bytes`): what a
// labeller gives when no voxel reaches the threshold (the engines' kNotFound).
core::Result<SparseLabels> no_labels(glm::ivec3 dims, std::size_t max_bytes);

struct SparseTrackingOptions {
  TrackParams track;
  // The renamed IDs of every timepoint are kept so the time slider can show any of them; together
  // at most this much (kResourceExhausted beyond, naming the timepoint).
  std::size_t max_label_bytes = std::size_t{512} << 20;
  // The dataset timepoint being worked on and the fraction of the whole range done; false cancels.
  std::function<bool(int timepoint, double fraction)> progress;
};

struct SparseTrackingResult {
  int first_timepoint = 0;
  int last_timepoint = 0;
  std::vector<SparseLabels> timepoints;  // first..last, renamed (track IDs)
  // In dataset timepoints.
  std::vector<Track> tracks;
  std::vector<TrackPoint> points;  // sorted by (track_id, t)
  std::vector<TrackEvent> events;
  bool optimal = true;
  std::size_t peak_tracker_bytes = 0;  // SparseTracker::peak_bytes
  std::size_t label_bytes = 0;         // the kept renamed IDs together
};

// Loads timepoint t's channel (a streamed channel is read box by box by the labeller).
using ChannelAt = std::function<core::Result<std::shared_ptr<const core::Volume>>(int t)>;

// Labels and tracks timepoints first..last (first < last) one at a time: a timepoint's channel and
// raw labels are dropped once it is tracked.
core::Result<SparseTrackingResult> track_sparse(const ChannelAt& channel_at, int first, int last,
                                                const SparseLabeller& labeller, const SparseTrackingOptions& options = {});

// The live label set of a sparse tracking run: tables and sparse IDs per timepoint, the tracks,
// and each track its hashed palette colour (`seed`: the run's Brainbow seed).
core::Result<LiveLabelResult> live_sparse_tracking(SparseTrackingResult tracked, std::uint32_t seed);

}  // namespace fluocast::label
