#include <gtest/gtest.h>

#include <string_view>
#include <vector>

#include "core/demo_dataset.hpp"
#include "label/batch.hpp"
#include "synthetic_cells.hpp"

namespace fluocast::label {
namespace {

using Args = std::vector<std::string_view>;

TEST(BatchCommands, ParsesBrainbowWithPasses) {
  const Args args = {"--dataset", "fly.tif", "--channel", "1", "--seed", "42", "--threshold", "0.2",
                     "--pass", "gradient:sigma=0.35:iterations=50", "--pass", "gradient:sigma=1.0:iterations=300:size=250",
                     "--cpu", "--components-csv", "c.csv", "--out", "labels.tif"};
  auto cmd = parse_brainbow_command(args);
  ASSERT_TRUE(cmd.ok()) << cmd.error().message;
  EXPECT_EQ(cmd->dataset, "fly.tif");
  EXPECT_EQ(cmd->channel, 1);
  EXPECT_EQ(cmd->params.seed, 42u);
  EXPECT_FLOAT_EQ(cmd->params.foreground_threshold, 0.2f);
  EXPECT_TRUE(cmd->cpu);
  EXPECT_EQ(cmd->components_csv, "c.csv");
  ASSERT_EQ(cmd->params.passes.size(), 2u);  // the thesis' Fig. 5.8 setting
  EXPECT_FLOAT_EQ(cmd->params.passes[0].measure.sigma, 0.35f);
  EXPECT_EQ(cmd->params.passes[1].iterations, 300);
  EXPECT_EQ(cmd->params.passes[1].size_limit, 250u);
}

TEST(BatchCommands, DefaultsAndCellPasses) {
  auto cmd = parse_brainbow_command(Args{"--dataset", "d", "--channel", "0", "--out", "o.tif"});
  ASSERT_TRUE(cmd.ok());
  EXPECT_EQ(cmd->params.passes.size(), 2u);
  EXPECT_EQ(cmd->params.passes[1].size_limit, 100u);  // Fig. 5.7
  auto pass = parse_pass("cell:t1=1:k1=0.01:k2=0.07:t3=0:k3=0.04:k4=0.07:iterations=50");
  ASSERT_TRUE(pass.ok()) << pass.error().message;
  EXPECT_EQ(pass->measure.kind, MeasureKind::kCell);
  EXPECT_FLOAT_EQ(pass->measure.cell.k3, 0.04f);
  auto track = parse_track_command(Args{"--dataset", "d", "--channel", "2", "--first", "3", "--last", "9",
                                        "--min-overlap", "5", "--out", "t.csv", "--events-csv", "e.csv"});
  ASSERT_TRUE(track.ok()) << track.error().message;
  EXPECT_EQ(track->first_timepoint, 3);
  EXPECT_EQ(track->last_timepoint, 9);
  EXPECT_EQ(track->track.min_overlap_voxels, 5u);
  EXPECT_EQ(track->params.passes[0].measure.kind, MeasureKind::kCell);  // tracking defaults to Fig. 5.14
}

TEST(BatchCommands, BadArgumentsAreClearErrors) {
  auto expect_error = [](const Args& args, std::string_view fragment) {
    auto cmd = parse_brainbow_command(args);
    ASSERT_FALSE(cmd.ok());
    EXPECT_EQ(cmd.error().code, core::ErrorCode::kInvalidArgument);
    EXPECT_NE(cmd.error().message.find(fragment), std::string::npos) << cmd.error().message;
  };
  expect_error({"--channel", "0", "--out", "o"}, "--dataset");
  expect_error({"--dataset", "d", "--out", "o"}, "--channel");
  expect_error({"--dataset", "d", "--channel", "0"}, "--out");
  expect_error({"--dataset", "d", "--channel", "x", "--out", "o"}, "--channel");
  expect_error({"--dataset", "d", "--channel", "0", "--out", "o", "--bogus", "1"}, "unknown option");
  expect_error({"--dataset", "d", "--channel", "0", "--out"}, "missing value");
  expect_error({"--dataset", "d", "--channel", "0", "--out", "o", "--pass", "gradient:sigma=0.5"}, "iterations");
  expect_error({"--dataset", "d", "--channel", "0", "--out", "o", "--pass", "gradient:sigma=-1:iterations=3"}, "sigma");
  expect_error({"--dataset", "d", "--channel", "0", "--out", "o", "--pass", "blur:iterations=3"}, "gradient, cell");
  expect_error({"--dataset", "d", "--channel", "0", "--out", "o", "--pass", "cell:k9=1:iterations=3"}, "k9");
  expect_error({"--dataset", "d", "--channel", "0", "--out", "o", "--threshold", "2"}, "threshold");
  expect_error({"--dataset", "d", "--channel", "0", "--out", "o", "--seed", "99999999999"}, "seed");
  expect_error({"--dataset", "d", "--channel", "0", "--out", "o", "--pass", "constant:iterations=200000"}, "iterations");
  auto track = parse_track_command(Args{"--dataset", "d", "--channel", "0", "--first", "5", "--last", "2", "--out", "t"});
  ASSERT_FALSE(track.ok());
  EXPECT_NE(track.error().message.find("--last"), std::string::npos);
}

TEST(BatchCommands, TracksADatasetOnTheCpu) {
  auto scene = reference::make_touching_cells({24, 24, 12}, 2, 2, 1, 9);
  core::DatasetInfo info;
  info.name = "cells";
  info.format = "demo";
  info.dims = scene.dims;
  info.channel_count = 1;
  info.timepoint_count = 3;
  std::vector<std::shared_ptr<const core::Timepoint>> tps;
  for (int t = 0; t < 3; ++t) {
    auto tp = std::make_shared<core::Timepoint>();
    tp->index = t;
    tp->channels.push_back(std::make_shared<core::Volume>(reference::render_cells(scene).volume));
    tps.push_back(tp);
    scene = reference::moved(scene, 1.0, 50 + t);
  }
  auto dataset = core::Dataset::from_timepoints(info, tps);
  BrainbowParams p;
  p.passes = reference::cell_scene_passes();
  int seen = 0;
  auto tracks = track_dataset(*dataset, 0, 1, -1, p, {}, nullptr, [&](int t, const LabelVolume&) { seen += t; });
  ASSERT_TRUE(tracks.ok()) << tracks.error().message;
  EXPECT_EQ(seen, 1 + 2);
  EXPECT_EQ(tracks->tracks.size(), 4u);
  EXPECT_EQ(tracks->points.size(), 8u);
  EXPECT_EQ(tracks->points.front().t, 1);  // dataset timepoints, not tracker steps
  EXPECT_FALSE(track_dataset(*dataset, 1, 0, -1, p, {}, nullptr).ok());
  EXPECT_FALSE(track_dataset(*dataset, 0, 2, 5, p, {}, nullptr).ok());
  int calls = 0;
  auto cancelled = track_dataset(*dataset, 0, 0, -1, p, {}, nullptr, {}, [&](const JobProgress&) { return ++calls < 2; });
  ASSERT_FALSE(cancelled.ok());
  EXPECT_EQ(cancelled.error().code, core::ErrorCode::kCancelled);
}

}  // namespace
}  // namespace fluocast::label
