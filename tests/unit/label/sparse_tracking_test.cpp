// The sparse tracker (issue #9 p5) against its CPU twin, the dense Tracker: on the same label
// volumes the same tracks, points, events and renamed IDs, whether the IDs come in raster order
// (components) or shuffled (Brainbow), in one brick or many, and with each timepoint labelled by
// tiled Brainbow (touching cells stay apart); and its bounds and errors.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <memory>

#include "label/brainbow.hpp"
#include "label/sparse_tracking.hpp"
#include "label/tracking.hpp"
#include "synthetic_cells.hpp"
#include "tracking_series.hpp"

namespace fluocast::label {
namespace {

constexpr int kEdge = render::HostLabelIds::kBrickEdge;

// The sparse form of a label volume (its labelled 32³ bricks) and its statistics.
SparseLabels sparse_of(const LabelVolume& labels, const core::Volume* intensity = nullptr) {
  render::SparseLabelIdsBuilder builder(labels.dims, std::size_t{1} << 30);
  std::vector<std::uint32_t> brick(static_cast<std::size_t>(kEdge) * kEdge * kEdge);
  for (int bz = 0; bz * kEdge < labels.dims.z; ++bz)
    for (int by = 0; by * kEdge < labels.dims.y; ++by)
      for (int bx = 0; bx * kEdge < labels.dims.x; ++bx) {
        const glm::ivec3 lo(bx * kEdge, by * kEdge, bz * kEdge);
        std::fill(brick.begin(), brick.end(), 0u);
        for (int z = 0; z < kEdge && lo.z + z < labels.dims.z; ++z)
          for (int y = 0; y < kEdge && lo.y + y < labels.dims.y; ++y)
            for (int x = 0; x < kEdge && lo.x + x < labels.dims.x; ++x)
              brick[(static_cast<std::size_t>(z) * kEdge + y) * kEdge + x] = labels.at(lo.x + x, lo.y + y, lo.z + z);
        builder.add_brick(lo, brick);
      }
  auto ids = builder.finish();
  EXPECT_TRUE(ids.ok());
  auto table = analyze_components(labels, intensity);
  EXPECT_TRUE(table.ok());
  return {ids.ok() ? *ids : nullptr, table.ok() ? *table : ComponentTable{}};
}

std::vector<std::uint32_t> expanded(const render::HostLabelIds& ids) {
  const glm::ivec3 d = ids.dims();
  std::vector<std::uint32_t> out(static_cast<std::size_t>(d.x) * d.y * d.z);
  ids.read_box({0, 0, 0}, d, out);
  return out;
}

void expect_same_tracks(std::span<const Track> dense, std::span<const Track> sparse) {
  ASSERT_EQ(dense.size(), sparse.size());
  for (std::size_t i = 0; i < dense.size(); ++i) {
    SCOPED_TRACE("track " + std::to_string(dense[i].id));
    EXPECT_EQ(dense[i].id, sparse[i].id);
    EXPECT_EQ(dense[i].first_t, sparse[i].first_t);
    EXPECT_EQ(dense[i].last_t, sparse[i].last_t);
    EXPECT_EQ(dense[i].parent_id, sparse[i].parent_id);
  }
}

void expect_same_points(std::span<const TrackPoint> dense, std::span<const TrackPoint> sparse) {
  ASSERT_EQ(dense.size(), sparse.size());
  for (std::size_t i = 0; i < dense.size(); ++i) {
    EXPECT_EQ(dense[i].track_id, sparse[i].track_id) << i;
    EXPECT_EQ(dense[i].t, sparse[i].t) << i;
    EXPECT_EQ(dense[i].voxels, sparse[i].voxels) << i;
    EXPECT_EQ(dense[i].centroid_um, sparse[i].centroid_um) << i;
  }
}

void expect_same_events(std::span<const TrackEvent> dense, std::span<const TrackEvent> sparse) {
  ASSERT_EQ(dense.size(), sparse.size());
  for (std::size_t i = 0; i < dense.size(); ++i) {
    EXPECT_EQ(dense[i].kind, sparse[i].kind) << i;
    EXPECT_EQ(dense[i].t, sparse[i].t) << i;
    EXPECT_EQ(dense[i].track_id, sparse[i].track_id) << i;
    EXPECT_EQ(dense[i].other_track_id, sparse[i].other_track_id) << i;
  }
}

// Feeds both trackers the same series and compares everything they give.
void expect_twins(const std::vector<LabelVolume>& series) {
  Tracker dense;
  SparseTracker sparse;
  for (std::size_t t = 0; t < series.size(); ++t) {
    SCOPED_TRACE("timepoint " + std::to_string(t));
    auto d = dense.add_timepoint(series[t]);
    ASSERT_TRUE(d.ok()) << d.error().message;
    auto s = sparse.add_timepoint(sparse_of(series[t]));
    ASSERT_TRUE(s.ok()) << s.error().message;
    EXPECT_TRUE(s->ids->sparse());
    EXPECT_EQ(expanded(*s->ids), d->ids) << "renamed IDs, voxel for voxel";
    auto table = analyze_components(*d);
    ASSERT_TRUE(table.ok());
    ASSERT_EQ(s->table.count(), table->count());
    for (std::size_t i = 0; i < table->count(); ++i) {
      EXPECT_EQ(s->table.components[i].id, table->components[i].id);
      EXPECT_EQ(s->table.components[i].voxels, table->components[i].voxels);
    }
  }
  expect_same_tracks(dense.tracks(), sparse.tracks());
  expect_same_points(dense.points(), sparse.points());
  expect_same_events(dense.events(), sparse.events());
  EXPECT_EQ(dense.all_matchings_optimal(), sparse.all_matchings_optimal());
}

LabelVolume line(std::vector<std::uint32_t> ids) {
  LabelVolume l({static_cast<int>(ids.size()), 1, 1}, {1, 1, 1});
  l.ids = std::move(ids);
  return l;
}

TEST(SparseTracker, EqualsTheDenseTrackerOnBirthsDeathsSplitsMerges) {
  // The dense tracker's own example (tracking_test.cpp): a split with a tie, a birth, a merge, a death.
  expect_twins({
      line({50, 50, 50, 0, 60, 60, 60, 60, 0, 0, 0, 0}),
      line({0, 9, 9, 9, 3, 3, 0, 4, 4, 0, 8, 8}),
      line({0, 5, 5, 5, 5, 5, 0, 0, 0, 0, 2, 2}),
      line({0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}),  // everything dies
      line({7, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 7}),  // a birth of a cell in two places
  });
}

TEST(SparseTracker, EqualsTheDenseTrackerOnShuffledBrainbowIdsAcrossBricks) {
  // Brainbow IDs are shuffled (not in raster order) and cells straddle 32³ brick borders: new
  // tracks must still be numbered by first voxel in the volume's raster order.
  auto scene = reference::make_touching_cells({72, 56, 20}, 4, 3, 1, 5);
  BrainbowParams p;
  p.passes = reference::cell_scene_passes();
  std::vector<LabelVolume> series;
  for (int t = 0; t < 4; ++t) {
    scene.seed = 40 + t;
    const auto frame = reference::render_cells(scene);
    p.seed = 900 + t;
    auto labels = run_brainbow_cpu(frame.volume, p);
    ASSERT_TRUE(labels.ok());
    series.push_back(std::move(*labels));
    scene = reference::moved(scene, 2.0, 3 + t);
  }
  expect_twins(series);
}

TEST(SparseTracker, TiledBrainbowTrackingSeparatesTouchingCellsAndEqualsTheDenseTracker) {
  // Issue #9 p5: a channel that cannot be tracked in whole label volumes is labelled per timepoint
  // by Synthetic Brainbow in tiles (the CPU twin of the render thread's labeller; faces at 32 cut
  // cells). Touching cells, which threshold components fuse, stay apart as tracks, and the sparse
  // tracker gives the dense Tracker's result on the same tiled labels.
  auto scene = reference::make_touching_cells({72, 56, 20}, 4, 3, 1, 5);
  const std::uint32_t cells = static_cast<std::uint32_t>(scene.cells.size());
  std::vector<reference::Rendered> frames;
  std::vector<std::shared_ptr<const core::Volume>> channels;
  for (int t = 0; t < 3; ++t) {
    scene.seed = 40 + t;
    frames.push_back(reference::render_cells(scene));
    channels.push_back(std::make_shared<const core::Volume>(frames.back().volume));
    scene = reference::moved(scene, 2.0, 3 + t);
  }
  BrainbowParams params;
  params.seed = 9;
  params.passes = tracking_passes();  // the live tracking preset
  TiledBrainbowOptions tiles;
  tiles.tile_core = 32;
  const SparseLabeller labeller = tiled_brainbow_labeller(params, tiles);

  std::vector<LabelVolume> tiled;
  for (const auto& channel : channels) {
    auto labels = labeller(channel, {});
    ASSERT_TRUE(labels.ok()) << labels.error().message;
    LabelVolume ids(channel->dims(), channel->spacing_um());
    labels->ids->read_box({0, 0, 0}, ids.dims, ids.ids);
    tiled.push_back(std::move(ids));
  }
  auto dense = track_labels(tiled);
  ASSERT_TRUE(dense.ok()) << dense.error().message;
  const ChannelAt channel_at = [&](int t) -> core::Result<std::shared_ptr<const core::Volume>> {
    return channels[static_cast<std::size_t>(t)];
  };
  auto sparse = track_sparse(channel_at, 0, 2, labeller);
  ASSERT_TRUE(sparse.ok()) << sparse.error().message;
  expect_same_tracks(dense->tracks, sparse->tracks);
  expect_same_points(dense->points, sparse->points);
  expect_same_events(dense->events, sparse->events);
  EXPECT_EQ(tracks_csv(dense->points), tracks_csv(sparse->points));
  ASSERT_EQ(sparse->timepoints.size(), 3u);
  for (std::size_t t = 0; t < 3; ++t) {
    EXPECT_EQ(expanded(*sparse->timepoints[t].ids), dense->labels[t].ids) << "timepoint " << t;
  }

  // The cells are tracks of their own: threshold components fuse them.
  auto fused = reference::threshold_labeller(params.foreground_threshold)(channels[0], {});
  ASSERT_TRUE(fused.ok());
  std::size_t longest = 0;
  for (const Track& track : sparse->tracks) longest += track.first_t == 0 && track.last_t == 2 ? 1 : 0;
  const auto links = reference::link_recovery(frames, dense->labels, cells);
  const auto matched = reference::match_to_truth(dense->labels[0], frames[0].truth);
  std::printf("[sparse-tracking] %u touching cells: %zu threshold components, %zu Brainbow components at t0 "
              "(%zu cells matched at IoU >= 0.8, mean %.3f), %zu tracks over all 3 timepoints, %d of %d links recovered\n",
              cells, fused->table.count(), sparse->timepoints[0].table.count(), matched.cells_above_08, matched.mean_iou,
              longest, links.recovered, links.links);
  EXPECT_LE(fused->table.count(), 2u) << "the threshold stand-in fuses touching cells";
  EXPECT_GE(matched.cells_above_08, cells * 3 / 4) << "a component per cell";
  EXPECT_GE(longest, cells * 3 / 4);
  EXPECT_GE(links.recovered, links.links * 3 / 4);
}

TEST(SparseTracker, ThresholdTrackingOfAStreamableSeriesEqualsDenseTracking) {
  // The same labeller on both sides: threshold components (sparse) and threshold_mask +
  // connected_components (whole volumes) give the same IDs; the trackers must give the same tracks.
  const glm::ivec3 dims{150, 120, 40};
  std::vector<core::Volume> channels;
  for (int t = 0; t < reference::kEventSeriesTimepoints; ++t) channels.push_back(reference::event_series_timepoint(dims, t));
  const float threshold = 0.1f;
  std::vector<LabelVolume> dense_labels;
  for (const auto& channel : channels) {
    auto mask = threshold_mask(channel, threshold);
    ASSERT_TRUE(mask.ok());
    auto components = connected_components(*mask, Connectivity::k26);
    ASSERT_TRUE(components.ok());
    dense_labels.push_back(std::move(*components));
  }
  auto dense = track_labels(dense_labels);
  ASSERT_TRUE(dense.ok());

  std::vector<std::pair<int, double>> progress;
  SparseTrackingOptions options;
  options.progress = [&](int t, double f) {
    progress.emplace_back(t, f);
    return true;
  };
  const int first = 3;  // dataset timepoints 3..6 hold the series' 0..3
  auto sparse = track_sparse(
      [&](int t) -> core::Result<std::shared_ptr<const core::Volume>> {
        return std::make_shared<const core::Volume>(channels[static_cast<std::size_t>(t - first)]);
      },
      first, first + reference::kEventSeriesTimepoints - 1, reference::threshold_labeller(threshold), options);
  ASSERT_TRUE(sparse.ok()) << sparse.error().message;

  std::map<TrackEventKind, int> kinds;
  for (const auto& e : dense->events) ++kinds[e.kind];
  EXPECT_EQ(kinds[TrackEventKind::kSplit], 1) << "the series holds every event";
  EXPECT_EQ(kinds[TrackEventKind::kMerge], 1);
  EXPECT_EQ(kinds[TrackEventKind::kBirth], 1);
  EXPECT_EQ(kinds[TrackEventKind::kDeath], 1);

  // Dataset timepoints on the sparse side.
  for (auto& tr : dense->tracks) {
    tr.first_t += first;
    tr.last_t += first;
  }
  for (auto& pt : dense->points) pt.t += first;
  for (auto& e : dense->events) e.t += first;
  expect_same_tracks(dense->tracks, sparse->tracks);
  expect_same_points(dense->points, sparse->points);
  expect_same_events(dense->events, sparse->events);
  EXPECT_EQ(tracks_csv(dense->points), tracks_csv(sparse->points));
  EXPECT_EQ(track_events_csv(dense->events), track_events_csv(sparse->events));
  ASSERT_EQ(sparse->timepoints.size(), dense->labels.size());
  std::size_t voxels = 0;
  for (std::size_t i = 0; i < dense->labels.size(); ++i) {
    EXPECT_EQ(expanded(*sparse->timepoints[i].ids), dense->labels[i].ids) << "timepoint " << i;
    // The kept table carries the channel's intensities, with track IDs.
    auto table = analyze_components(dense->labels[i], &channels[i]);
    ASSERT_TRUE(table.ok());
    ASSERT_EQ(sparse->timepoints[i].table.count(), table->count());
    for (std::size_t k = 0; k < table->count(); ++k) {
      EXPECT_EQ(sparse->timepoints[i].table.components[k].id, table->components[k].id);
      EXPECT_EQ(sparse->timepoints[i].table.components[k].mean_intensity, table->components[k].mean_intensity);
    }
    voxels += static_cast<std::size_t>(table->foreground_voxels);
  }
  // Memory follows the labelled bricks: far below four dense timepoints (4 B per voxel each).
  const std::size_t dense_bytes = static_cast<std::size_t>(dims.x) * dims.y * dims.z * 4;
  EXPECT_LT(sparse->label_bytes, 2 * dense_bytes);
  EXPECT_LT(sparse->peak_tracker_bytes, 3 * dense_bytes);
  EXPECT_GT(voxels, 0u);
  // Progress per timepoint, in order, within [0, 1).
  ASSERT_FALSE(progress.empty());
  EXPECT_EQ(progress.front().first, first);
  EXPECT_EQ(progress.back().first, first + reference::kEventSeriesTimepoints - 1);
  for (std::size_t i = 1; i < progress.size(); ++i) {
    EXPECT_GE(progress[i].second, progress[i - 1].second);
    EXPECT_GE(progress[i].first, progress[i - 1].first);
  }
  EXPECT_LT(progress.back().second, 1.0);

  auto live = live_sparse_tracking(std::move(*sparse), 7);
  ASSERT_TRUE(live.ok());
  EXPECT_TRUE(live->tracking);
  EXPECT_EQ(live->sparse_series.size(), 4u);
  EXPECT_EQ(live->components.size(), 4u);
  EXPECT_TRUE(live->labels.empty());
  ASSERT_EQ(live->lookup.size(), live->tracks.tracks.size() + 1);
  EXPECT_EQ(live->lookup[1], hashed_color(1, 7));
}

TEST(SparseTracker, BoundsCancelAndBadInput) {
  const glm::ivec3 dims{96, 80, 24};
  std::vector<core::Volume> channels;
  for (int t = 0; t < 3; ++t) channels.push_back(reference::event_series_timepoint(dims, t));
  const ChannelAt channel_at = [&](int t) -> core::Result<std::shared_ptr<const core::Volume>> {
    if (t >= static_cast<int>(channels.size())) return core::make_error(core::ErrorCode::kNotFound, "no such timepoint");
    return std::make_shared<const core::Volume>(channels[static_cast<std::size_t>(t)]);
  };
  const auto labeller = reference::threshold_labeller(0.1f);
  EXPECT_EQ(track_sparse(channel_at, 1, 1, labeller).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(track_sparse(channel_at, -1, 1, labeller).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(track_sparse(channel_at, 0, 5, labeller).error().code, core::ErrorCode::kNotFound) << "the loader's error";
  EXPECT_EQ(track_sparse(channel_at, 0, 1, {}).error().code, core::ErrorCode::kInvalidArgument);

  SparseTrackingOptions small;
  small.max_label_bytes = 4096;  // less than one labelled brick
  auto bounded = track_sparse(channel_at, 0, 2, labeller, small);
  ASSERT_FALSE(bounded.ok());
  EXPECT_EQ(bounded.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(bounded.error().message.find("timepoint"), std::string::npos) << bounded.error().message;

  int calls = 0;
  SparseTrackingOptions cancelling;
  cancelling.progress = [&](int t, double) { return ++calls < 3 || t < 1; };
  auto cancelled = track_sparse(channel_at, 0, 2, labeller, cancelling);
  ASSERT_FALSE(cancelled.ok());
  EXPECT_EQ(cancelled.error().code, core::ErrorCode::kCancelled);

  // Timepoints of another size, IDs without their table, no IDs at all.
  SparseTracker tracker;
  ASSERT_TRUE(tracker.add_timepoint(sparse_of(line({1, 1, 0, 2}))).ok());
  auto other = tracker.add_timepoint(sparse_of(line({1, 1, 0})));
  ASSERT_FALSE(other.ok());
  EXPECT_EQ(other.error().code, core::ErrorCode::kInvalidArgument);
  SparseLabels untabled = sparse_of(line({3, 3, 0, 4}));
  untabled.table.components.pop_back();
  EXPECT_EQ(tracker.add_timepoint(untabled).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(tracker.add_timepoint(SparseLabels{}).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(tracker.timepoints(), 1) << "a refused timepoint changes nothing";

  // A timepoint without foreground ends every track (no error), also labelled by Brainbow.
  const auto dark = std::make_shared<const core::Volume>(core::Volume(dims, core::DataType::kU8, {0.5, 0.5, 1.0}));
  BrainbowParams brainbow;
  brainbow.passes = tracking_passes();
  for (const auto& labels : {labeller, tiled_brainbow_labeller(brainbow)}) {
    auto none = labels(dark, {});
    ASSERT_TRUE(none.ok()) << none.error().message;
    EXPECT_EQ(none->table.count(), 0u);
    EXPECT_EQ(none->ids->brick_count(), 0u);
    EXPECT_EQ(none->ids->dims(), dims);
  }
}

}  // namespace
}  // namespace fluocast::label
