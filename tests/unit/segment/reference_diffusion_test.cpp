// The CPU twin's own guarantees (SPEC §6, issue #6 item 8): monotone and bounded iterations, the
// transfer function stopping growth, separation of structures across a dim gap, the eraser from a
// second view, degenerate volumes and extreme parameters without NaN.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "reference/segment/paint_reference.hpp"
#include "reference/segment/synthetic_tubes.hpp"

namespace fluocast::reference {
namespace {

using segment::BrushSettings;
using segment::BrushType;

constexpr glm::ivec3 kDims{64, 64, 32};
const segment::Viewport kView{128, 128};

core::Volume empty_mask(const core::Volume& like) { return core::Volume(like.dims(), core::DataType::kU8, like.spacing_um()); }

BrushSettings tube_brush() {
  BrushSettings b;
  b.inner_radius_px = 8;
  b.outer_radius_px = 60;  // wide enough to cover the neighbouring tube
  b.seed_threshold = 0.3;
  return b;
}

TEST(StoppingFunction, FollowsEquation49) {
  BrushSettings b;
  b.seed_threshold = 0.5;
  b.value_falloff = 0.01;
  EXPECT_EQ(stopping(b, 0.0, 0.0), 0.0);                 // transparent
  EXPECT_EQ(stopping(b, 0.7, 0.0), 1.0);                 // above τ
  EXPECT_NEAR(stopping(b, 0.45, 0.0), std::exp(-0.0025 / 0.01), 1e-12);
  EXPECT_EQ(stopping(b, 0.2, 0.0), 0.0);                 // beyond 3σ (0.212)
  b.three_sigma_cutoff = false;
  EXPECT_GT(stopping(b, 0.2, 0.0), 0.0);
  b.value_falloff = 0.0;
  EXPECT_EQ(stopping(b, 0.49, 0.0), 0.0);                // hard stop
  b = BrushSettings{};
  b.edge_falloff = 0.04;
  b.edge_threshold = 0.1;
  EXPECT_EQ(stopping(b, 0.5, 0.05), 1.0);
  EXPECT_NEAR(stopping(b, 0.5, 0.2), std::exp(-0.01 / 0.04), 1e-12);
  EXPECT_TRUE(std::isfinite(stopping(b, std::numeric_limits<double>::quiet_NaN(), 0.0)));
  EXPECT_EQ(stopping(b, std::numeric_limits<double>::quiet_NaN(), 0.0), 0.0);
}

TEST(TransferFunctionTwin, IdentityAtDefaultsAndWindowed) {
  core::ChannelParams tf;
  EXPECT_NEAR(tf_value(tf, 0.37, 0.0), 0.37, 1e-12);
  tf.low_threshold = 0.5;
  EXPECT_EQ(tf_value(tf, 0.37, 0.0), 0.0);
  tf.invert = true;
  EXPECT_NEAR(tf_value(tf, 0.3, 0.0), 0.7, 1e-12);
  EXPECT_EQ(tf_scaled(tf, 1.0, std::numeric_limits<double>::quiet_NaN()), 0.0);
}

TEST(ReferenceDiffusion, StrokeOnOneTubeSelectsItAcrossTheDimGap) {
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}, {44, 16, 4, 4, 59}});
  const auto stroke = stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                         {{20, 6, 16}, {20, 32, 16}, {20, 58, 16}}, tube_brush());
  std::size_t last_sum = 0;
  core::Volume previous = empty_mask(tubes.volume);
  bool monotone = true;
  auto out = paint_stroke(tubes.volume, {}, stroke, empty_mask(tubes.volume), 2, [&](const core::Volume& m) {
    const auto a = previous.as<const std::uint8_t>();
    const auto b = m.as<const std::uint8_t>();
    std::size_t sum = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (b[i] < a[i]) monotone = false;
      sum += b[i];
    }
    EXPECT_GE(sum, last_sum);
    last_sum = sum;
    previous = m;
  });
  ASSERT_TRUE(out.ok()) << out.error().message;
  EXPECT_TRUE(monotone);
  EXPECT_GT(out->run.iterations, 0);
  EXPECT_LE(out->run.iterations, segment::kMaxIterations);
  EXPECT_GE(mask_iou(out->mask, tubes.truth[0]), 0.9);
  EXPECT_LT(mask_iou(out->mask, tubes.truth[1]), 0.01);
}

TEST(ReferenceDiffusion, TransparentVoxelsStopTheGrowth) {
  // Two tubes joined by a bridge of value 0.35: visible under the default TF (the selection
  // crosses), transparent with the TF's low threshold at 0.5 (it stops).
  auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}, {44, 16, 4, 4, 59}, {32, 16, 3, 30, 34}});
  // Tube 2 (the bridge, along y at x = 32) only exists in rows 30..34; widen it along x.
  for (int z = 13; z <= 19; ++z)
    for (int y = 30; y <= 34; ++y)
      for (int x = 20; x <= 44; ++x) {
        auto& v = tubes.volume.as<std::uint8_t>()[tubes.volume.index(x, y, z)];
        if (v < 128) v = static_cast<std::uint8_t>(0.35 * 255);
      }
  tubes.volume.compute_range();
  BrushSettings b = tube_brush();
  b.seed_threshold = 0.6;
  b.value_falloff = 0.3;  // generous: growth continues through 0.35 ...
  b.outer_radius_px = 120;
  const auto stroke = stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                         {{20, 10, 16}, {20, 54, 16}}, b);
  core::ChannelParams visible;
  auto crossed = paint_stroke(tubes.volume, visible, stroke, empty_mask(tubes.volume), 2);
  ASSERT_TRUE(crossed.ok());
  EXPECT_GE(selected_fraction(crossed->mask, tubes.truth[1]), 0.5);
  core::ChannelParams windowed;
  windowed.low_threshold = 0.5;  // ... unless the TF hides the bridge
  auto stopped = paint_stroke(tubes.volume, windowed, stroke, empty_mask(tubes.volume), 2);
  ASSERT_TRUE(stopped.ok());
  EXPECT_LT(mask_iou(stopped->mask, tubes.truth[1]), 0.01);
  EXPECT_GE(mask_iou(stopped->mask, tubes.truth[0]), 0.9);
}

TEST(ReferenceDiffusion, EraserFromASecondViewRemovesTheOccludedTube) {
  // Tube B lies under tube A as seen from the top: one top-view stroke selects both.
  const auto tubes = make_tube_volume(kDims, {{32, 8, 4, 4, 59}, {32, 24, 4, 4, 59}});
  BrushSettings b = tube_brush();
  b.outer_radius_px = 20;
  const auto select = stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                         {{32, 6, 16}, {32, 58, 16}}, b);
  auto both = paint_stroke(tubes.volume, {}, select, empty_mask(tubes.volume), 2);
  ASSERT_TRUE(both.ok());
  EXPECT_GE(selected_fraction(both->mask, tubes.truth[0]), 0.9);
  EXPECT_GE(selected_fraction(both->mask, tubes.truth[1]), 0.9);
  // From the front (looking along +y) the tubes are two disks; erase the lower one.
  const auto erase = stroke_over_voxels(tubes.volume, core::StandardView::kFront, core::Projection::kOrthographic,
                                        kView, {{32, 32, 24}}, b, BrushType::kErase);
  auto erased = paint_stroke(tubes.volume, {}, erase, both->mask, 2);
  ASSERT_TRUE(erased.ok());
  EXPECT_GE(mask_iou(erased->mask, tubes.truth[0]), 0.9);
  EXPECT_LT(mask_iou(erased->mask, tubes.truth[1]), 0.01);
}

TEST(ReferenceDiffusion, DiffusionBrushOnlyGrowsTheExistingMask) {
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}});
  const auto stroke = stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                         {{20, 32, 16}}, tube_brush(), BrushType::kDiffuse);
  auto nothing = paint_stroke(tubes.volume, {}, stroke, empty_mask(tubes.volume), 1);
  ASSERT_TRUE(nothing.ok());
  EXPECT_EQ(count_differing(nothing->mask, empty_mask(tubes.volume)), 0u);
  core::Volume one = empty_mask(tubes.volume);
  one.as<std::uint8_t>()[one.index(20, 32, 16)] = 255;
  auto grown = paint_stroke(tubes.volume, {}, stroke, one, 1);
  ASSERT_TRUE(grown.ok());
  auto s = segment::compute_mask_stats(grown->mask);
  ASSERT_TRUE(s.ok());
  EXPECT_GT(s->selected_voxels, 500u);
}

TEST(ReferenceDiffusion, DegenerateVolumesStayFiniteAndBounded) {
  // One slice; constant; float with NaN/Inf — with extreme brush settings.
  std::vector<core::Volume> volumes;
  volumes.emplace_back(glm::ivec3(32, 32, 1), core::DataType::kU8);
  for (auto& v : volumes.back().as<std::uint8_t>()) v = 200;
  volumes.emplace_back(glm::ivec3(16, 16, 16), core::DataType::kU16);
  for (auto& v : volumes.back().as<std::uint16_t>()) v = 1000;
  volumes.emplace_back(glm::ivec3(16, 16, 8), core::DataType::kF32);
  {
    auto f = volumes.back().as<float>();
    for (std::size_t i = 0; i < f.size(); ++i) {
      f[i] = i % 7 == 0 ? std::numeric_limits<float>::quiet_NaN()
             : i % 11 == 0 ? std::numeric_limits<float>::infinity() : 0.5f;
    }
  }
  for (auto& v : volumes) v.compute_range();
  std::vector<BrushSettings> brushes(4);
  brushes[1].seed_threshold = 1.0;
  brushes[1].value_falloff = 1.0;
  brushes[2].value_falloff = 0.0;
  brushes[2].edge_falloff = 100.0;
  brushes[2].three_sigma_cutoff = false;
  brushes[3].inner_radius_px = 0.5;
  brushes[3].outer_radius_px = kView.width * 4.0;
  brushes[3].iterations = segment::kMaxIterations;
  core::ChannelParams boundary;
  boundary.boundary_low = 0.2;
  for (const auto& v : volumes) {
    const glm::dvec3 c = glm::dvec3(v.dims()) * 0.5 - 0.5;
    for (const auto& b : brushes) {
      for (const auto& tf : {core::ChannelParams{}, boundary}) {
        const auto stroke = stroke_over_voxels(v, core::StandardView::kTop, core::Projection::kPerspective, kView, {c}, b);
        auto out = paint_stroke(v, tf, stroke, empty_mask(v), 1);
        ASSERT_TRUE(out.ok()) << out.error().message;
        EXPECT_LE(out->run.iterations, segment::kMaxIterations);
        // Bounded iterations: a finite run either converged or used up its budget.
        if (!out->run.changed_per_iteration.empty() && out->run.changed_per_iteration.back() != 0) {
          EXPECT_EQ(out->run.iterations, segment::effective_iterations(
                                             b, segment::stamp_radius_px(b, b.outer_radius_px, 0.5),
                                             segment::ViewProjection(stroke.camera, stroke.viewport),
                                             segment::VolumeFrame{v.dims(), v.spacing_um()}));
        }
      }
    }
  }
  // A constant volume above τ: everything inside the stroke's cylinder ends up selected.
  const auto& flat = volumes[0];
  BrushSettings b;
  b.outer_radius_px = 20;
  const auto stroke = stroke_over_voxels(flat, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                         {{16, 16, 0}}, b);
  auto out = paint_stroke(flat, {}, stroke, empty_mask(flat), 1);
  ASSERT_TRUE(out.ok());
  auto s = segment::compute_mask_stats(out->mask);
  ASSERT_TRUE(s.ok());
  // 32 voxels fill 128/1.1 pixels: a 20 px radius is about 5.5 voxels → ~95 voxels.
  EXPECT_GT(s->selected_voxels, 60u);
  EXPECT_LT(s->selected_voxels, 130u);
  EXPECT_TRUE(out->run.converged);
}

TEST(ReferenceDiffusion, BadInputIsAnError) {
  const auto tubes = make_tube_volume({16, 16, 8}, {});
  auto stroke = stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                   {{8, 8, 4}});
  stroke.points[0].pressure = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(paint_stroke(tubes.volume, {}, stroke, empty_mask(tubes.volume)).ok());
  stroke.points[0].pressure = 0.5;
  EXPECT_FALSE(paint_stroke(tubes.volume, {}, stroke, core::Volume({8, 8, 8}, core::DataType::kU8)).ok());
  segment::SeedGrowthRequest g;
  EXPECT_FALSE(grow_from_seeds(tubes.volume, {}, g).ok());
  g.seeds = {{16, 0, 0}};
  EXPECT_FALSE(grow_from_seeds(tubes.volume, {}, g).ok());
}

TEST(ReferenceDiffusion, SeedGrowthFillsTheSeededTubeOnly) {
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}, {44, 16, 4, 4, 59}});
  segment::SeedGrowthRequest g;
  g.brush.seed_threshold = 0.3;
  g.brush.iterations = 80;
  g.seeds = {{20, 32, 16}};
  auto out = grow_from_seeds(tubes.volume, {}, g, 2);
  ASSERT_TRUE(out.ok());
  EXPECT_GE(mask_iou(out->mask, tubes.truth[0]), 0.9);
  EXPECT_LT(mask_iou(out->mask, tubes.truth[1]), 0.01);
}

TEST(ReferenceDiffusion, ThreadsDoNotChangeTheResult) {
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}});
  const auto stroke = stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                         {{20, 6, 16}, {20, 58, 16}}, tube_brush());
  auto one = paint_stroke(tubes.volume, {}, stroke, empty_mask(tubes.volume), 1);
  auto four = paint_stroke(tubes.volume, {}, stroke, empty_mask(tubes.volume), 4);
  ASSERT_TRUE(one.ok());
  ASSERT_TRUE(four.ok());
  EXPECT_EQ(count_differing(one->mask, four->mask), 0u);
}

}  // namespace
}  // namespace fluocast::reference
