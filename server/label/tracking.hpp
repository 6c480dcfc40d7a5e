#pragma once
// Cell tracking by ID matching (thesis §5.3.2, SPEC §8): labels per timepoint; a bipartite overlap
// graph between consecutive timepoints (edge weight = overlapping voxels); a maximum-weight
// bipartite matching (Hungarian algorithm per connected component of the graph, exact); matched IDs
// are renamed to the earlier timepoint's track ID so a cell keeps its ID and colour. Unmatched new
// IDs are births, or splits when they overlap a tracked cell; unmatched old IDs are deaths, or
// merges when they overlap a cell of the next timepoint.
#include <cstdint>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "label/components.hpp"
#include "label/label_volume.hpp"

namespace fluocast::label {

struct OverlapEdge {
  std::uint32_t from_id = 0;  // ID at timepoint t
  std::uint32_t to_id = 0;    // ID at timepoint t+1
  std::uint64_t voxels = 0;   // overlapping voxels (the weight)
  bool operator==(const OverlapEdge&) const = default;
};

// Edges sorted by (from_id, to_id); dims must match.
core::Result<std::vector<OverlapEdge>> overlap_graph(const LabelVolume& from, const LabelVolume& to);

struct Matching {
  std::vector<OverlapEdge> edges;  // chosen edges, sorted by (from_id, to_id)
  std::uint64_t total_weight = 0;
  bool optimal = true;  // false when a component exceeded max_exact_nodes and greedy was used
};

// Maximum-weight matching of a bipartite graph given as edges (parallel edges are summed).
// Components with more than max_exact_nodes nodes fall back to greedy (heaviest edge first).
Matching max_weight_matching(std::span<const OverlapEdge> edges, std::size_t max_exact_nodes = 3000);

enum class TrackEventKind : std::uint8_t { kBirth, kDeath, kSplit, kMerge };
const char* track_event_name(TrackEventKind kind);

struct TrackEvent {
  TrackEventKind kind = TrackEventKind::kBirth;
  int t = 0;                     // timepoint where the track starts (birth/split) or was last seen (death/merge)
  std::uint32_t track_id = 0;
  std::uint32_t other_track_id = 0;  // split: the parent; merge: the track it merged into
};

struct TrackPoint {
  std::uint32_t track_id = 0;
  int t = 0;
  glm::dvec3 centroid_um{0.0};
  std::uint64_t voxels = 0;
};

struct Track {
  std::uint32_t id = 0;
  int first_t = 0;
  int last_t = 0;
  std::uint32_t parent_id = 0;  // split from (0: born or present at t = 0)
};

struct TrackParams {
  std::uint64_t min_overlap_voxels = 1;  // lighter edges are ignored
};

// The linking both trackers share (dense label volumes here, sparse 32³ bricks in
// sparse_tracking.hpp): given the overlap graph of the previous timepoint's track IDs with the next
// timepoint's IDs, it renames matched IDs to their tracks and records births, deaths, splits,
// merges and the points. It sees IDs and edges only, never voxels.
class TrackLinker {
 public:
  explicit TrackLinker(TrackParams params = {}) : params_(params) {}
  // Starts timepoint timepoints(): `edges` = overlap of the previous timepoint's track IDs
  // (from_id) with this timepoint's IDs (to_id), ignored at t = 0; `ids_in_raster_order` = this
  // timepoint's nonzero IDs, each once, in raster order of its first voxel (new tracks are numbered
  // in that order); `previous_tracks` = the track IDs present at t − 1, sorted. Returns ID → track ID.
  std::unordered_map<std::uint32_t, std::uint32_t> link(std::span<const OverlapEdge> edges,
                                                        std::span<const std::uint32_t> ids_in_raster_order,
                                                        std::span<const std::uint32_t> previous_tracks);
  // Ends the timepoint started by link(): its points from the statistics of its renamed labels
  // (IDs = track IDs); the next link() starts the next timepoint.
  void record_points(const ComponentTable& renamed);

  int timepoints() const { return t_; }
  const std::vector<Track>& tracks() const { return tracks_; }
  const std::vector<TrackPoint>& points() const { return points_; }
  const std::vector<TrackEvent>& events() const { return events_; }
  bool all_matchings_optimal() const { return optimal_; }

 private:
  TrackParams params_;
  int t_ = 0;
  std::uint32_t next_track_ = 1;
  std::vector<Track> tracks_;  // index = id − 1
  std::vector<TrackPoint> points_;
  std::vector<TrackEvent> events_;
  bool optimal_ = true;
};

// Feeds timepoints one at a time so a long series needs only two label volumes in memory.
class Tracker {
 public:
  explicit Tracker(TrackParams params = {}) : linker_(params) {}
  // Renames the IDs of the next timepoint to track IDs and returns the renamed volume.
  core::Result<LabelVolume> add_timepoint(const LabelVolume& labels);

  int timepoints() const { return linker_.timepoints(); }
  const std::vector<Track>& tracks() const { return linker_.tracks(); }
  const std::vector<TrackPoint>& points() const { return linker_.points(); }
  const std::vector<TrackEvent>& events() const { return linker_.events(); }
  bool all_matchings_optimal() const { return linker_.all_matchings_optimal(); }

 private:
  TrackLinker linker_;
  LabelVolume previous_;  // renamed (track IDs)
};

// Trackers count timepoints from 0: moves tracks, points and events of a run that began at
// dataset timepoint `first` to dataset timepoints.
void shift_timepoints(int first, std::span<Track> tracks, std::span<TrackPoint> points, std::span<TrackEvent> events);

struct TrackResult {
  std::vector<LabelVolume> labels;  // renamed per timepoint
  std::vector<Track> tracks;
  std::vector<TrackPoint> points;   // sorted by (track_id, t)
  std::vector<TrackEvent> events;
  bool optimal = true;
};

core::Result<TrackResult> track_labels(std::span<const LabelVolume> per_timepoint, const TrackParams& params = {});

// `track_id,t,x_um,y_um,z_um,voxels`, one row per track per timepoint, sorted by track then t.
std::string tracks_csv(std::span<const TrackPoint> points);
// `kind,t,track_id,other_track_id`.
std::string track_events_csv(std::span<const TrackEvent> events);

}  // namespace fluocast::label
