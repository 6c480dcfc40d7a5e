#include "label/sparse_tracking.hpp"

#include <algorithm>
#include <string>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "label/palette.hpp"

namespace fluocast::label {

namespace {

constexpr int kEdge = render::HostLabelIds::kBrickEdge;
constexpr std::size_t kBrickVoxels = static_cast<std::size_t>(kEdge) * kEdge * kEdge;

core::Error cancelled() { return core::make_error(core::ErrorCode::kCancelled, "cancelled"); }

std::string size_text(std::size_t bytes) {
  return bytes >= (std::size_t{1} << 20) ? std::to_string(bytes >> 20) + " MiB" : std::to_string(bytes >> 10) + " KiB";
}

// Rough bytes of an unordered_map entry (node, key, value, bucket pointer).
template <typename Map>
std::size_t map_bytes(const Map& map) {
  return map.size() * (sizeof(typename Map::value_type) + 2 * sizeof(void*)) + map.bucket_count() * sizeof(void*);
}

// Calls visit(origin) for each 32³ brick of `labels` that holds a label, in brick index order,
// with that brick's IDs in `ids` (kBrickVoxels, x-fastest; 0 past the volume's end).
template <typename Visit>
void for_each_labelled_brick(const render::HostLabelIds& labels, std::vector<std::uint32_t>& ids, Visit&& visit) {
  const glm::ivec3 grid = (labels.dims() + kEdge - 1) / kEdge;
  const glm::ivec3 brick_size(kEdge);
  for (int bz = 0; bz < grid.z; ++bz)
    for (int by = 0; by < grid.y; ++by)
      for (int bx = 0; bx < grid.x; ++bx) {
        const glm::ivec3 lo = glm::ivec3(bx, by, bz) * kEdge;
        if (!labels.any_label(lo, lo + brick_size)) continue;
        labels.read_box(lo, brick_size, ids);
        visit(lo);
      }
}

}  // namespace

core::Result<SparseLabels> SparseTracker::add_timepoint(const SparseLabels& labels) {
  const int t = linker_.timepoints();
  if (!labels.ids) return core::make_error(core::ErrorCode::kInvalidArgument, "timepoint " + std::to_string(t) + " has no label IDs");
  const render::HostLabelIds& now = *labels.ids;
  const glm::ivec3 dims = now.dims();
  if (previous_ && previous_->dims() != dims) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            "timepoint " + std::to_string(t) + " differs in size from the previous one");
  }
  std::vector<std::uint32_t> ids(kBrickVoxels), before(kBrickVoxels);

  // Pass 1, over the bricks labelled now: each ID's first voxel in raster order (a brick's own
  // raster order is the volume's restricted to it, so its first hit of an ID is that brick's
  // minimum), and the overlap with the previous timepoint where it has labels too.
  std::unordered_map<std::uint32_t, std::uint64_t> first_voxel;
  std::unordered_map<std::uint64_t, std::uint64_t> weights;  // (track << 32 | ID) → voxels
  for_each_labelled_brick(now, ids, [&](glm::ivec3 lo) {
    std::uint32_t last = 0;
    for (int z = 0; z < kEdge; ++z)
      for (int y = 0; y < kEdge; ++y)
        for (int x = 0; x < kEdge; ++x) {
          const std::uint32_t id = ids[(static_cast<std::size_t>(z) * kEdge + y) * kEdge + x];
          if (id == 0 || id == last) continue;
          last = id;
          const std::uint64_t g =
              (static_cast<std::uint64_t>(lo.z + z) * static_cast<std::uint64_t>(dims.y) + static_cast<std::uint64_t>(lo.y + y)) *
                  static_cast<std::uint64_t>(dims.x) + static_cast<std::uint64_t>(lo.x + x);
          auto [it, inserted] = first_voxel.try_emplace(id, g);
          if (!inserted && g < it->second) it->second = g;
        }
    if (!previous_ || !previous_->any_label(lo, lo + kEdge)) return;
    previous_->read_box(lo, glm::ivec3(kEdge), before);
    // Runs of one (track, ID) pair are common inside cells: count them before the map.
    std::uint64_t run_key = 0, run = 0;
    for (std::size_t i = 0; i < kBrickVoxels; ++i) {
      const std::uint32_t a = before[i], b = ids[i];
      if (a == 0 || b == 0) continue;
      const std::uint64_t key = (std::uint64_t{a} << 32) | b;
      if (key != run_key) {
        if (run > 0) weights[run_key] += run;
        run_key = key;
        run = 0;
      }
      ++run;
    }
    if (run > 0) weights[run_key] += run;
  });
  if (first_voxel.size() != labels.table.count() ||
      std::any_of(first_voxel.begin(), first_voxel.end(), [&](const auto& f) { return labels.table.find(f.first) == nullptr; })) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            "timepoint " + std::to_string(t) + ": the label IDs and their component table disagree");
  }
  std::vector<std::pair<std::uint64_t, std::uint32_t>> by_first;
  by_first.reserve(first_voxel.size());
  for (const auto& [id, g] : first_voxel) by_first.emplace_back(g, id);
  std::sort(by_first.begin(), by_first.end());
  std::vector<std::uint32_t> in_raster_order;
  in_raster_order.reserve(by_first.size());
  for (const auto& f : by_first) in_raster_order.push_back(f.second);
  // Sorted by (track, ID) like overlap_graph: ties between equal overlaps resolve the same way.
  std::vector<OverlapEdge> edges;
  edges.reserve(weights.size());
  for (const auto& [key, w] : weights) edges.push_back({static_cast<std::uint32_t>(key >> 32), static_cast<std::uint32_t>(key), w});
  std::sort(edges.begin(), edges.end(),
            [](const OverlapEdge& x, const OverlapEdge& y) { return std::tie(x.from_id, x.to_id) < std::tie(y.from_id, y.to_id); });
  const std::size_t bookkeeping = map_bytes(first_voxel) + map_bytes(weights) + by_first.size() * 16 +
                                  edges.size() * sizeof(OverlapEdge) + 2 * kBrickVoxels * sizeof(std::uint32_t);
  weights.clear();
  first_voxel.clear();

  const auto rename = linker_.link(edges, in_raster_order, previous_tracks_);

  // Pass 2: the renamed IDs, brick by brick (a brick's run of one ID maps once).
  render::SparseLabelIdsBuilder builder(dims, max_label_bytes_);
  for_each_labelled_brick(now, ids, [&](glm::ivec3 lo) {
    std::uint32_t last = 0, last_track = 0;
    for (auto& id : ids) {
      if (id == 0) continue;
      if (id != last) {
        last = id;
        last_track = rename.at(id);
      }
      id = last_track;
    }
    builder.add_brick(lo, ids);
  });
  const std::size_t renamed_bytes = builder.bytes();
  auto built = builder.finish();
  if (!built) {
    if (built.error().code == core::ErrorCode::kResourceExhausted) {
      return core::make_error(core::ErrorCode::kResourceExhausted, "the tracked labels of timepoint " + std::to_string(t) +
                                                                       " need more than " + size_text(max_label_bytes_) +
                                                                       " on the host; track a smaller region");
    }
    return built.error();
  }
  SparseLabels out;
  out.ids = std::move(*built);
  out.table = labels.table;
  for (auto& c : out.table.components) c.id = rename.at(c.id);
  std::sort(out.table.components.begin(), out.table.components.end(),
            [](const ComponentStats& a, const ComponentStats& b) { return a.id < b.id; });
  linker_.record_points(out.table);

  peak_bytes_ = std::max(peak_bytes_, now.host_bytes() + (previous_ ? previous_->host_bytes() : 0) + renamed_bytes +
                                          bookkeeping + map_bytes(rename));
  previous_ = out.ids;
  previous_tracks_.clear();
  for (const ComponentStats& c : out.table.components) previous_tracks_.push_back(c.id);
  return out;
}

SparseLabels sparse_labels_of(TiledBrainbowResult labelled) {
  return SparseLabels{std::move(labelled.labels), std::move(labelled.table)};
}

core::Result<SparseLabels> no_labels(glm::ivec3 dims, std::size_t max_bytes) {
  render::SparseLabelIdsBuilder empty(dims, max_bytes);
  auto ids = empty.finish();
  if (!ids) return ids.error();
  return SparseLabels{std::move(*ids), {}};
}

SparseLabeller tiled_brainbow_labeller(BrainbowParams params, TiledBrainbowOptions options) {
  return [params = std::move(params), options](const std::shared_ptr<const core::Volume>& channel,
                                               const std::function<bool(double)>& progress) -> core::Result<SparseLabels> {
    if (!channel) return core::make_error(core::ErrorCode::kInvalidArgument, "no channel to label");
    auto labelled = tiled_brainbow_cpu(channel, params, options, progress);
    if (!labelled) {
      // No voxel at the threshold: a timepoint without cells (kNotFound is only that here).
      if (labelled.error().code == core::ErrorCode::kNotFound) return no_labels(channel->dims(), options.max_label_bytes);
      return labelled.error();
    }
    return sparse_labels_of(std::move(*labelled));
  };
}

core::Result<SparseTrackingResult> track_sparse(const ChannelAt& channel_at, int first, int last,
                                                const SparseLabeller& labeller, const SparseTrackingOptions& options) {
  if (!channel_at || !labeller) return core::make_error(core::ErrorCode::kInvalidArgument, "no timepoints to track");
  if (first < 0 || last <= first) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "tracking needs a first timepoint before the last");
  }
  const int span = last - first + 1;
  SparseTracker tracker(options.track, options.max_label_bytes);
  SparseTrackingResult result;
  result.first_timepoint = first;
  result.last_timepoint = last;
  for (int t = first; t <= last; ++t) {
    const double done = static_cast<double>(t - first) / span;
    if (options.progress && !options.progress(t, done)) return cancelled();
    SparseLabels labels;
    {
      auto channel = channel_at(t);
      if (!channel) return channel.error();
      // Labelling takes most of a timepoint's time; the tracking pass the rest.
      auto labelled = labeller(*channel, [&](double f) {
        return !options.progress || options.progress(t, done + 0.9 * std::clamp(f, 0.0, 1.0) / span);
      });
      if (!labelled) return labelled.error();
      labels = std::move(*labelled);
    }
    if (options.progress && !options.progress(t, done + 0.9 / span)) return cancelled();
    auto renamed = tracker.add_timepoint(labels);
    if (!renamed) return renamed.error();
    labels = {};  // the raw IDs go before the next timepoint is labelled
    result.label_bytes += renamed->ids->host_bytes();
    if (result.label_bytes > options.max_label_bytes) {
      return core::make_error(core::ErrorCode::kResourceExhausted,
                              "the tracked labels of timepoints " + std::to_string(first) + "–" + std::to_string(t) +
                                  " need more than " + size_text(options.max_label_bytes) +
                                  " on the host; track fewer timepoints or a smaller region");
    }
    result.timepoints.push_back(std::move(*renamed));
  }
  result.tracks = tracker.tracks();
  result.points = tracker.points();
  result.events = tracker.events();
  result.optimal = tracker.all_matchings_optimal();
  result.peak_tracker_bytes = tracker.peak_bytes();
  shift_timepoints(first, result.tracks, result.points, result.events);  // the tracker counts from 0
  std::sort(result.points.begin(), result.points.end(),
            [](const TrackPoint& a, const TrackPoint& b) { return std::tie(a.track_id, a.t) < std::tie(b.track_id, b.t); });
  return result;
}

core::Result<LiveLabelResult> live_sparse_tracking(SparseTrackingResult tracked, std::uint32_t seed) {
  LiveLabelResult out;
  out.tracking = true;
  out.first_timepoint = tracked.first_timepoint;
  out.last_timepoint = tracked.last_timepoint;
  // A track keeps one colour at every timepoint. Hashed, not neighbour-distinct: that colouring
  // needs every timepoint's adjacency, i.e. the whole volumes.
  out.colors.entries.reserve(tracked.tracks.size());
  for (const Track& track : tracked.tracks) out.colors.entries.push_back({track.id, hashed_color(track.id, seed)});
  auto lookup = dense_color_lookup(out.colors);
  if (!lookup) return lookup.error();
  out.lookup = std::move(*lookup);
  for (SparseLabels& labels : tracked.timepoints) {
    out.components.push_back(std::move(labels.table));
    out.sparse_series.push_back(std::move(labels.ids));
  }
  out.tracks.tracks = std::move(tracked.tracks);
  out.tracks.points = std::move(tracked.points);
  out.tracks.events = std::move(tracked.events);
  out.tracks.optimal = tracked.optimal;
  return out;
}

}  // namespace fluocast::label
