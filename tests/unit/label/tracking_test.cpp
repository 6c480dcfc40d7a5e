#include <gtest/gtest.h>

#include <map>
#include <random>

#include "label/brainbow.hpp"
#include "label/tracking.hpp"
#include "reference_label.hpp"
#include "synthetic_cells.hpp"

namespace fluocast::label {
namespace {

TEST(Matching, BeatsGreedyOnTheClassicExample) {
  const std::vector<OverlapEdge> edges = {{1, 1, 10}, {1, 2, 9}, {2, 1, 8}};
  const Matching m = max_weight_matching(edges);
  EXPECT_TRUE(m.optimal);
  EXPECT_EQ(m.total_weight, 17u);
  EXPECT_EQ(m.edges, (std::vector<OverlapEdge>{{1, 2, 9}, {2, 1, 8}}));
}

TEST(Matching, OptimalAgainstBruteForceOnRandomSmallGraphs) {
  std::mt19937 rng(123);
  for (int trial = 0; trial < 300; ++trial) {
    const int left = 1 + trial % 6, right = 1 + (trial / 6) % 7;
    std::bernoulli_distribution has_edge(0.45);
    std::uniform_int_distribution<int> weight(1, 40);
    std::vector<OverlapEdge> edges;
    for (int a = 1; a <= left; ++a)
      for (int b = 1; b <= right; ++b)
        if (has_edge(rng)) edges.push_back({std::uint32_t(a * 7), std::uint32_t(b * 3), std::uint64_t(weight(rng))});
    const Matching m = max_weight_matching(edges);
    ASSERT_EQ(m.total_weight, reference::brute_force_matching_weight(edges)) << "trial " << trial;
    std::map<std::uint32_t, int> from_uses, to_uses;
    for (const auto& e : m.edges) {
      ASSERT_EQ(++from_uses[e.from_id], 1);
      ASSERT_EQ(++to_uses[e.to_id], 1);
    }
  }
  EXPECT_EQ(max_weight_matching({}).total_weight, 0u);
}

TEST(Matching, GreedyFallbackIsFlagged) {
  std::vector<OverlapEdge> edges;
  for (std::uint32_t i = 1; i <= 30; ++i) edges.push_back({i, i, 5});
  for (std::uint32_t i = 1; i < 30; ++i) edges.push_back({i, i + 1, 1});
  const Matching exact = max_weight_matching(edges);
  const Matching greedy = max_weight_matching(edges, 10);
  EXPECT_TRUE(exact.optimal);
  EXPECT_FALSE(greedy.optimal);
  EXPECT_EQ(exact.total_weight, 150u);
  EXPECT_EQ(greedy.total_weight, 150u);
}

LabelVolume line(std::vector<std::uint32_t> ids) {
  LabelVolume l({static_cast<int>(ids.size()), 1, 1}, {1, 1, 1});
  l.ids = std::move(ids);
  return l;
}

TEST(Tracker, RenamesBirthsDeathsSplitsMerges) {
  // t0: cells 50 and 60. t1: 50 moved and renamed 9, 60 split into 3 and 4, a new cell 8 appears.
  // t2: 9 and 3 merge into 5; 4 dies; 8 stays (renamed 2).
  const std::vector<LabelVolume> series = {
      line({50, 50, 50, 0, 60, 60, 60, 60, 0, 0, 0, 0}),
      line({0, 9, 9, 9, 3, 3, 0, 4, 4, 0, 8, 8}),
      line({0, 5, 5, 5, 5, 5, 0, 0, 0, 0, 2, 2}),
  };
  auto r = track_labels(series);
  ASSERT_TRUE(r.ok());
  // Track IDs: 1 = cell 50, 2 = cell 60; at t1 9→1, the heavier half of 60 (3 or 4: tie → 3 first)
  // keeps 2, the other half is a split (track 3), cell 8 is a birth (track 4).
  EXPECT_EQ(r->labels[0].ids, (std::vector<std::uint32_t>{1, 1, 1, 0, 2, 2, 2, 2, 0, 0, 0, 0}));
  const auto& t1 = r->labels[1].ids;
  EXPECT_EQ(t1[1], 1u);
  EXPECT_TRUE((t1[4] == 2u && t1[7] == 3u) || (t1[4] == 3u && t1[7] == 2u));
  EXPECT_EQ(t1[10], 4u);
  const auto& t2 = r->labels[2].ids;
  EXPECT_EQ(t2[1], 1u);  // the merged cell keeps the heavier overlap's track (3 voxels of track 1)
  EXPECT_EQ(t2[10], 4u);
  std::map<TrackEventKind, int> kinds;
  for (const auto& e : r->events) ++kinds[e.kind];
  EXPECT_EQ(kinds[TrackEventKind::kSplit], 1);
  EXPECT_EQ(kinds[TrackEventKind::kBirth], 1);
  EXPECT_EQ(kinds[TrackEventKind::kMerge], 1);
  EXPECT_EQ(kinds[TrackEventKind::kDeath], 1);
  EXPECT_EQ(r->tracks.size(), 4u);
  EXPECT_EQ(r->tracks[0].last_t, 2);

  const std::string csv = tracks_csv(r->points);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "track_id,t,x_um,y_um,z_um,voxels");
  EXPECT_NE(csv.find("\n1,0,1.5000,0.5000,0.5000,3\n"), std::string::npos) << csv;
  EXPECT_NE(track_events_csv(r->events).find("split,1,"), std::string::npos);
}

TEST(Tracker, BadInput) {
  EXPECT_FALSE(track_labels({}).ok());
  const std::vector<LabelVolume> mismatch = {line({1, 1}), line({1, 1, 1})};
  auto r = track_labels(mismatch);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
  const std::vector<LabelVolume> empty = {line({0, 0}), line({0, 0})};
  EXPECT_TRUE(track_labels(empty)->points.empty());
}

TEST(Tracker, RecoversLinksOfMovingBrainbowCells) {
  auto scene = reference::make_touching_cells({48, 48, 16}, 4, 4, 1, 21);
  scene.noise_amplitude = 0.03;
  const int timepoints = 5;
  std::vector<reference::Rendered> frames;
  std::vector<LabelVolume> labels;
  BrainbowParams p;
  p.passes = reference::cell_scene_passes();
  for (int t = 0; t < timepoints; ++t) {
    scene.seed = 100 + t;
    frames.push_back(reference::render_cells(scene));
    p.seed = 1000 + t;  // a new seed per timepoint: IDs differ, tracking must rename them
    auto l = run_brainbow_cpu(frames.back().volume, p);
    ASSERT_TRUE(l.ok());
    labels.push_back(std::move(*l));
    scene = reference::moved(scene, 1.5, 7 + t);
  }
  auto r = track_labels(labels);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->optimal);
  const auto links = reference::link_recovery(frames, r->labels, static_cast<std::uint32_t>(scene.cells.size()));
  EXPECT_GE(links.recovered, 0.95 * links.links) << links.recovered << " of " << links.links;
}

}  // namespace
}  // namespace fluocast::label
