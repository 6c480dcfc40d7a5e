#include "label/tracking.hpp"

#include <algorithm>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <tuple>
#include <unordered_set>

#include "label/components.hpp"

namespace fluocast::label {
namespace {

// Hungarian algorithm (shortest augmenting paths with potentials), rows ≤ cols, minimizing cost.
// Returns for each row the assigned column.
std::vector<int> hungarian(const std::vector<std::int64_t>& cost, int rows, int cols) {
  const std::int64_t inf = std::numeric_limits<std::int64_t>::max() / 4;
  std::vector<std::int64_t> u(rows + 1, 0), v(cols + 1, 0);
  std::vector<int> p(cols + 1, 0), way(cols + 1, 0);
  auto a = [&](int i, int j) { return cost[static_cast<std::size_t>(i - 1) * cols + (j - 1)]; };
  for (int i = 1; i <= rows; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<std::int64_t> minv(cols + 1, inf);
    std::vector<char> used(cols + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      std::int64_t delta = inf;
      int j1 = 0;
      for (int j = 1; j <= cols; ++j) {
        if (used[j]) continue;
        const std::int64_t cur = a(i0, j) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= cols; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> row_to_col(rows, -1);
  for (int j = 1; j <= cols; ++j)
    if (p[j] != 0) row_to_col[p[j] - 1] = j - 1;
  return row_to_col;
}

struct Component {
  std::vector<std::uint32_t> from;
  std::vector<std::uint32_t> to;
  std::vector<OverlapEdge> edges;
};

}  // namespace

const char* track_event_name(TrackEventKind kind) {
  switch (kind) {
    case TrackEventKind::kBirth: return "birth";
    case TrackEventKind::kDeath: return "death";
    case TrackEventKind::kSplit: return "split";
    case TrackEventKind::kMerge: return "merge";
  }
  return "unknown";
}

core::Result<std::vector<OverlapEdge>> overlap_graph(const LabelVolume& from, const LabelVolume& to) {
  if (auto s = validate(from); !s) return s.error();
  if (auto s = validate(to); !s) return s.error();
  if (from.dims != to.dims) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "timepoints differ in size; cannot overlap labels");
  }
  std::unordered_map<std::uint64_t, std::uint64_t> weights;
  for (std::size_t i = 0; i < from.ids.size(); ++i) {
    const std::uint32_t a = from.ids[i], b = to.ids[i];
    if (a != 0 && b != 0) ++weights[(std::uint64_t{a} << 32) | b];
  }
  std::vector<OverlapEdge> edges;
  edges.reserve(weights.size());
  for (auto [key, w] : weights) edges.push_back({static_cast<std::uint32_t>(key >> 32), static_cast<std::uint32_t>(key), w});
  std::sort(edges.begin(), edges.end(),
            [](const OverlapEdge& x, const OverlapEdge& y) { return std::tie(x.from_id, x.to_id) < std::tie(y.from_id, y.to_id); });
  return edges;
}

Matching max_weight_matching(std::span<const OverlapEdge> input, std::size_t max_exact_nodes) {
  // Merge parallel edges and drop weightless ones.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint64_t> merged;
  for (const auto& e : input)
    if (e.voxels > 0) merged[{e.from_id, e.to_id}] += e.voxels;
  // Connected components over nodes: from-nodes get even keys, to-nodes odd keys.
  std::unordered_map<std::uint64_t, std::size_t> node_index;
  std::vector<std::size_t> parent;
  auto node = [&](std::uint64_t key) {
    auto [it, inserted] = node_index.try_emplace(key, parent.size());
    if (inserted) parent.push_back(parent.size());
    return it->second;
  };
  auto find = [&](std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (const auto& [k, w] : merged) {
    const std::size_t a = find(node(std::uint64_t{k.first} << 1)), b = find(node((std::uint64_t{k.second} << 1) | 1));
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  std::unordered_map<std::size_t, Component> components;
  for (const auto& [k, w] : merged) {
    Component& c = components[find(node_index[std::uint64_t{k.first} << 1])];
    c.edges.push_back({k.first, k.second, w});
    c.from.push_back(k.first);
    c.to.push_back(k.second);
  }
  Matching result;
  for (auto& [root, c] : components) {
    std::sort(c.from.begin(), c.from.end());
    c.from.erase(std::unique(c.from.begin(), c.from.end()), c.from.end());
    std::sort(c.to.begin(), c.to.end());
    c.to.erase(std::unique(c.to.begin(), c.to.end()), c.to.end());
    if (c.edges.size() == 1) {
      result.edges.push_back(c.edges[0]);
      continue;
    }
    if (c.from.size() + c.to.size() > max_exact_nodes) {
      result.optimal = false;
      std::sort(c.edges.begin(), c.edges.end(), [](const OverlapEdge& x, const OverlapEdge& y) {
        return x.voxels != y.voxels ? x.voxels > y.voxels : std::tie(x.from_id, x.to_id) < std::tie(y.from_id, y.to_id);
      });
      std::unordered_map<std::uint32_t, bool> from_used, to_used;
      for (const auto& e : c.edges) {
        if (from_used[e.from_id] || to_used[e.to_id]) continue;
        from_used[e.from_id] = to_used[e.to_id] = true;
        result.edges.push_back(e);
      }
      continue;
    }
    // Rows = the smaller side. Cost = −weight; a non-edge costs 0 and means "unmatched".
    const bool from_rows = c.from.size() <= c.to.size();
    const auto& rows = from_rows ? c.from : c.to;
    const auto& cols = from_rows ? c.to : c.from;
    auto pos = [](const std::vector<std::uint32_t>& v, std::uint32_t id) {
      return static_cast<int>(std::lower_bound(v.begin(), v.end(), id) - v.begin());
    };
    const int nr = static_cast<int>(rows.size()), nc = static_cast<int>(cols.size());
    std::vector<std::int64_t> cost(static_cast<std::size_t>(nr) * nc, 0);
    std::map<std::pair<int, int>, const OverlapEdge*> by_cell;
    for (const auto& e : c.edges) {
      const int r = pos(rows, from_rows ? e.from_id : e.to_id);
      const int col = pos(cols, from_rows ? e.to_id : e.from_id);
      cost[static_cast<std::size_t>(r) * nc + col] = -static_cast<std::int64_t>(e.voxels);
      by_cell[{r, col}] = &e;
    }
    const std::vector<int> assignment = hungarian(cost, nr, nc);
    for (int r = 0; r < nr; ++r) {
      if (auto it = by_cell.find({r, assignment[r]}); it != by_cell.end()) result.edges.push_back(*it->second);
    }
  }
  std::sort(result.edges.begin(), result.edges.end(),
            [](const OverlapEdge& x, const OverlapEdge& y) { return std::tie(x.from_id, x.to_id) < std::tie(y.from_id, y.to_id); });
  for (const auto& e : result.edges) result.total_weight += e.voxels;
  return result;
}

std::unordered_map<std::uint32_t, std::uint32_t> TrackLinker::link(std::span<const OverlapEdge> edges,
                                                                   std::span<const std::uint32_t> ids_in_raster_order,
                                                                   std::span<const std::uint32_t> previous_tracks) {
  std::unordered_map<std::uint32_t, std::uint32_t> rename;  // this timepoint's ID → track ID
  auto new_track = [&](std::uint32_t parent) {
    const std::uint32_t id = next_track_++;
    tracks_.push_back({id, t_, t_, parent});
    return id;
  };
  if (t_ == 0) {
    for (auto id : ids_in_raster_order)
      if (!rename.contains(id)) rename[id] = new_track(0);
    return rename;
  }
  std::vector<OverlapEdge> kept;
  for (const auto& e : edges)
    if (e.voxels >= params_.min_overlap_voxels) kept.push_back(e);
  const Matching matching = max_weight_matching(kept);
  optimal_ = optimal_ && matching.optimal;
  std::unordered_map<std::uint32_t, std::uint32_t> matched_from;  // old track → new ID
  for (const auto& e : matching.edges) {
    rename[e.to_id] = e.from_id;
    matched_from[e.from_id] = e.to_id;
    tracks_[e.from_id - 1].last_t = t_;
  }
  // Heaviest overlap of each unmatched node, for splits and merges.
  std::unordered_map<std::uint32_t, OverlapEdge> best_for_new, best_for_old;
  for (const auto& e : kept) {
    if (!rename.contains(e.to_id)) {
      auto [it, ins] = best_for_new.try_emplace(e.to_id, e);
      if (!ins && e.voxels > it->second.voxels) it->second = e;
    }
    if (!matched_from.contains(e.from_id)) {
      auto [it, ins] = best_for_old.try_emplace(e.from_id, e);
      if (!ins && e.voxels > it->second.voxels) it->second = e;
    }
  }
  // New IDs in raster order so track numbering is deterministic.
  for (auto id : ids_in_raster_order) {
    if (rename.contains(id)) continue;
    if (auto it = best_for_new.find(id); it != best_for_new.end()) {
      const std::uint32_t track = new_track(it->second.from_id);
      rename[id] = track;
      events_.push_back({TrackEventKind::kSplit, t_, track, it->second.from_id});
    } else {
      const std::uint32_t track = new_track(0);
      rename[id] = track;
      events_.push_back({TrackEventKind::kBirth, t_, track, 0});
    }
  }
  // Old tracks that ended at t−1.
  for (auto track : previous_tracks) {
    if (matched_from.contains(track)) continue;
    if (auto it = best_for_old.find(track); it != best_for_old.end()) {
      events_.push_back({TrackEventKind::kMerge, t_ - 1, track, rename[it->second.to_id]});
    } else {
      events_.push_back({TrackEventKind::kDeath, t_ - 1, track, 0});
    }
  }
  return rename;
}

void TrackLinker::record_points(const ComponentTable& renamed) {
  for (const auto& c : renamed.components) points_.push_back({c.id, t_, c.centroid_um, c.voxels});
  ++t_;
}

core::Result<LabelVolume> Tracker::add_timepoint(const LabelVolume& labels) {
  if (auto s = validate(labels); !s) return s.error();
  const int t = linker_.timepoints();
  if (t > 0 && labels.dims != previous_.dims) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "timepoint " + std::to_string(t) + " differs in size from the previous one");
  }
  std::vector<std::uint32_t> in_raster_order;
  {
    std::unordered_set<std::uint32_t> seen;
    for (auto id : labels.ids)
      if (id != 0 && seen.insert(id).second) in_raster_order.push_back(id);
  }
  std::vector<OverlapEdge> edges;
  std::vector<std::uint32_t> previous_tracks;
  if (t > 0) {
    auto graph = overlap_graph(previous_, labels);
    if (!graph) return graph.error();
    edges = std::move(*graph);
    std::unordered_set<std::uint32_t> present;
    for (auto id : previous_.ids)
      if (id != 0) present.insert(id);
    previous_tracks.assign(present.begin(), present.end());
    std::sort(previous_tracks.begin(), previous_tracks.end());
  }
  const auto rename = linker_.link(edges, in_raster_order, previous_tracks);
  LabelVolume renamed(labels.dims, labels.spacing_um);
  for (std::size_t i = 0; i < labels.ids.size(); ++i)
    if (labels.ids[i] != 0) renamed.ids[i] = rename.at(labels.ids[i]);
  auto table = analyze_components(renamed, nullptr);
  if (!table) return table.error();
  linker_.record_points(*table);
  previous_ = renamed;
  return renamed;
}

void shift_timepoints(int first, std::span<Track> tracks, std::span<TrackPoint> points, std::span<TrackEvent> events) {
  for (auto& tr : tracks) {
    tr.first_t += first;
    tr.last_t += first;
  }
  for (auto& p : points) p.t += first;
  for (auto& e : events) e.t += first;
}

core::Result<TrackResult> track_labels(std::span<const LabelVolume> per_timepoint, const TrackParams& params) {
  if (per_timepoint.empty()) return core::make_error(core::ErrorCode::kInvalidArgument, "tracking needs at least one timepoint");
  Tracker tracker(params);
  TrackResult result;
  for (const auto& labels : per_timepoint) {
    auto renamed = tracker.add_timepoint(labels);
    if (!renamed) return renamed.error();
    result.labels.push_back(std::move(*renamed));
  }
  result.tracks = tracker.tracks();
  result.points = tracker.points();
  std::sort(result.points.begin(), result.points.end(),
            [](const TrackPoint& a, const TrackPoint& b) { return std::tie(a.track_id, a.t) < std::tie(b.track_id, b.t); });
  result.events = tracker.events();
  result.optimal = tracker.all_matchings_optimal();
  return result;
}

std::string tracks_csv(std::span<const TrackPoint> points) {
  std::vector<TrackPoint> sorted(points.begin(), points.end());
  std::sort(sorted.begin(), sorted.end(),
            [](const TrackPoint& a, const TrackPoint& b) { return std::tie(a.track_id, a.t) < std::tie(b.track_id, b.t); });
  std::string out = "track_id,t,x_um,y_um,z_um,voxels\n";
  char line[160];
  for (const auto& p : sorted) {
    std::snprintf(line, sizeof line, "%u,%d,%.4f,%.4f,%.4f,%llu\n", p.track_id, p.t, p.centroid_um.x, p.centroid_um.y,
                  p.centroid_um.z, static_cast<unsigned long long>(p.voxels));
    out += line;
  }
  return out;
}

std::string track_events_csv(std::span<const TrackEvent> events) {
  std::string out = "kind,t,track_id,other_track_id\n";
  char line[96];
  for (const auto& e : events) {
    std::snprintf(line, sizeof line, "%s,%d,%u,%u\n", track_event_name(e.kind), e.t, e.track_id, e.other_track_id);
    out += line;
  }
  return out;
}

}  // namespace fluocast::label
