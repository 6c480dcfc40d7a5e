// Stroke validation: every bad field is an Error naming it; good defaults pass.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "segment/brush.hpp"
#include "segment/seed_growth.hpp"

namespace fluocast::segment {
namespace {

StrokeRequest good_request() {
  StrokeRequest r;
  r.viewport = {128, 96};
  r.camera = core::standard_camera(core::StandardView::kTop, {64, 64, 32}, 128.0 / 96.0, core::Projection::kOrthographic);
  r.points = {{{0.4, 0.5}, 0.5}, {{0.6, 0.5}, 0.7}};
  return r;
}

void expect_invalid(const StrokeRequest& r, const char* fragment) {
  const auto s = validate(r);
  ASSERT_FALSE(s.ok()) << fragment;
  EXPECT_EQ(s.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(s.error().message.find(fragment), std::string::npos) << s.error().message;
}

TEST(BrushValidation, DefaultsAndAGoodStrokePass) {
  EXPECT_TRUE(validate(BrushSettings{}).ok());
  EXPECT_TRUE(validate(good_request()).ok());
}

TEST(BrushValidation, EmptyStrokeIsAnError) {
  auto r = good_request();
  r.points.clear();
  expect_invalid(r, "no points");
}

TEST(BrushValidation, NanAndOutOfRangeValuesAreErrors) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  auto r = good_request();
  r.points[1].pressure = 1.5;
  expect_invalid(r, "pressure");
  r = good_request();
  r.points[0].pressure = nan;
  expect_invalid(r, "pressure");
  r = good_request();
  r.points[0].position.x = nan;
  expect_invalid(r, "point 0 x");
  r = good_request();
  r.points[1].position.y = inf;
  expect_invalid(r, "point 1 y");
  r = good_request();
  r.brush.inner_radius_px = 0.0;
  expect_invalid(r, "inner_radius");
  r = good_request();
  r.brush.inner_radius_px = 40.0;  // > outer 30
  expect_invalid(r, "outer_radius_px must be >=");
  r = good_request();
  r.brush.seed_threshold = -0.1;
  expect_invalid(r, "seed_threshold");
  r = good_request();
  r.brush.value_falloff = nan;
  expect_invalid(r, "value_falloff");
  r = good_request();
  r.brush.iterations = kMaxIterations + 1;
  expect_invalid(r, "iterations");
  r = good_request();
  r.brush.iterations = -1;
  expect_invalid(r, "iterations");
}

TEST(BrushValidation, ViewportCameraClipAndWeightsAreChecked) {
  auto r = good_request();
  r.viewport = {0, 10};
  expect_invalid(r, "viewport");
  r = good_request();
  r.viewport = {kMaxViewportSide + 1, 10};
  expect_invalid(r, "viewport");
  r = good_request();
  r.camera.distance = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(validate(r).ok());
  r = good_request();
  r.clip_planes.resize(7);
  expect_invalid(r, "clip planes");
  r = good_request();
  r.clip_planes = {ClipPlane{{0, 0, 0}, 1.0}};
  expect_invalid(r, "zero normal");
  r = good_request();
  r.weight_map = WeightMap{10, 10, std::vector<float>(100, 1.0f)};
  expect_invalid(r, "weight map must match");
  r = good_request();
  r.weight_map = WeightMap{128, 96, std::vector<float>(128 * 96, 1.0f)};
  EXPECT_TRUE(validate(r).ok());
  r.weight_map->weights[5] = std::numeric_limits<float>::quiet_NaN();
  expect_invalid(r, "weight map values");
}

TEST(BrushValidation, TooManyPointsIsAnError) {
  auto r = good_request();
  r.points.assign(kMaxStrokePoints + 1, StrokePoint{});
  expect_invalid(r, "more than");
}

TEST(Pressure, MouseGivesNominalRadiusAndPenIsBounded) {
  EXPECT_DOUBLE_EQ(pressure_radius_factor(0.5), 1.0);
  EXPECT_DOUBLE_EQ(pressure_radius_factor(0.0), 0.1);
  EXPECT_DOUBLE_EQ(pressure_radius_factor(1.0), 2.0);
  BrushSettings b;
  EXPECT_DOUBLE_EQ(stamp_radius_px(b, 10.0, 0.25), 5.0);
  b.pressure_scales_size = false;
  EXPECT_DOUBLE_EQ(stamp_radius_px(b, 10.0, 0.25), 10.0);
}

TEST(SeedParsing, AcceptsTripletsAndRejectsTheRest) {
  auto s = parse_seed("3,14,15");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(*s, glm::ivec3(3, 14, 15));
  for (const char* bad : {"", "1,2", "1,2,3,4", "a,b,c", "-1,2,3", "1, 2,3", "1,2,3x", ",,"}) {
    EXPECT_FALSE(parse_seed(bad).ok()) << bad;
  }
}

}  // namespace
}  // namespace fluocast::segment

#include "segment/segment_command.hpp"

namespace fluocast::segment {
namespace {

core::Result<SegmentCommand> parse(std::vector<std::string_view> args) { return parse_segment_command(args); }

TEST(SegmentCommand, ParsesTheIssueExample) {
  auto c = parse({"--dataset", "stacks/brain.tif", "--channel", "1", "--seed", "10,20,3", "--seed", "11,20,3",
                  "--threshold", "0.25", "--falloff", "0.01", "--iterations", "40", "--out", "mask.tif"});
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->dataset, "stacks/brain.tif");
  EXPECT_EQ(c->channel, 1);
  EXPECT_EQ(c->out, "mask.tif");
  ASSERT_EQ(c->request.seeds.size(), 2u);
  EXPECT_EQ(c->request.seeds[1], glm::ivec3(11, 20, 3));
  EXPECT_DOUBLE_EQ(c->request.brush.seed_threshold, 0.25);
  EXPECT_DOUBLE_EQ(c->request.brush.value_falloff, 0.01);
  EXPECT_EQ(c->request.brush.iterations, 40);
  auto d = parse({"--dataset", "a", "--channel", "0", "--seed", "1,2,3", "--out", "m.tif"});
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->request.brush.iterations, kDefaultBatchIterations);
}

TEST(SegmentCommand, RejectsBadArguments) {
  const std::vector<std::vector<std::string_view>> bad = {
      {},
      {"--dataset", "a", "--channel", "0", "--out", "m.tif"},                       // no seed
      {"--dataset", "a", "--seed", "1,2,3", "--out", "m.tif"},                       // no channel
      {"--channel", "0", "--seed", "1,2,3", "--out", "m.tif"},                       // no dataset
      {"--dataset", "a", "--channel", "0", "--seed", "1,2,3"},                       // no out
      {"--dataset", "a", "--channel", "x", "--seed", "1,2,3", "--out", "m"},         // bad int
      {"--dataset", "a", "--channel", "-1", "--seed", "1,2,3", "--out", "m"},        // negative
      {"--dataset", "a", "--channel", "0", "--seed", "1,2", "--out", "m"},           // bad seed
      {"--dataset", "a", "--channel", "0", "--seed", "1,2,3", "--out", "m", "--threshold", "nan"},
      {"--dataset", "a", "--channel", "0", "--seed", "1,2,3", "--out", "m", "--threshold", "2"},  // range
      {"--dataset", "a", "--channel", "0", "--seed", "1,2,3", "--out", "m", "--iterations", "5000"},
      {"--dataset", "a", "--channel", "0", "--seed", "1,2,3", "--out", "m", "--bogus", "1"},
      {"--dataset", "a", "--channel", "0", "--seed", "1,2,3", "--out"},              // missing value
  };
  for (const auto& args : bad) {
    auto c = parse(args);
    EXPECT_FALSE(c.ok()) << (args.empty() ? "(none)" : std::string(args.back()));
    if (!c.ok()) {
      EXPECT_EQ(c.error().code, core::ErrorCode::kInvalidArgument);
    }
  }
}

}  // namespace
}  // namespace fluocast::segment
