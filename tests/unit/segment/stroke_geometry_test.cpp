// Stroke rasterization, the voxel → pixel projection (the inverse of the renderer's make_ray) and
// the conservative brick culling.
#include <cmath>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "segment/brick_list.hpp"
#include "segment/stroke_raster.hpp"
#include "segment/view_projection.hpp"

namespace fluocast::segment {
namespace {

StrokeRequest request_for(core::Projection projection, glm::dvec3 extent, Viewport viewport) {
  StrokeRequest r;
  r.viewport = viewport;
  r.camera = core::standard_camera(core::StandardView::kTop, extent, double(viewport.width) / viewport.height, projection);
  return r;
}

TEST(StrokeRaster, SinglePointIsTwoConcentricDisks) {
  auto r = request_for(core::Projection::kOrthographic, {64, 64, 32}, {200, 100});
  r.brush.inner_radius_px = 5;
  r.brush.outer_radius_px = 12;
  r.points = {{{0.5, 0.5}, 0.5}};
  auto raster = rasterize_stroke(r);
  ASSERT_TRUE(raster.ok());
  std::size_t inner = 0;
  std::size_t outer = 0;
  for (int y = 0; y < 100; ++y) {
    for (int x = 0; x < 200; ++x) {
      const double d = std::hypot(x + 0.5 - 100.0, y + 0.5 - 50.0);
      const Coverage c = raster->at(x, y);
      EXPECT_EQ(c == Coverage::kInner, d <= 5.0) << x << "," << y;
      EXPECT_EQ(c != Coverage::kNone, d <= 12.0) << x << "," << y;
      inner += c == Coverage::kInner;
      outer += c != Coverage::kNone;
    }
  }
  EXPECT_NEAR(double(inner), M_PI * 25, 10.0);
  EXPECT_NEAR(double(outer), M_PI * 144, 20.0);
  EXPECT_EQ(raster->covered_pixels(), outer);
  EXPECT_TRUE(raster->any_covered(95, 45, 105, 55));
  EXPECT_FALSE(raster->any_covered(0, 0, 50, 20));
  EXPECT_DOUBLE_EQ(raster->max_outer_radius_px(), 12.0);
}

TEST(StrokeRaster, SegmentsSweepAndPressureScales) {
  auto r = request_for(core::Projection::kOrthographic, {64, 64, 32}, {200, 100});
  r.brush.inner_radius_px = 4;
  r.brush.outer_radius_px = 8;
  r.points = {{{0.2, 0.5}, 0.5}, {{0.8, 0.5}, 1.0}};
  auto raster = rasterize_stroke(r);
  ASSERT_TRUE(raster.ok());
  // Along the segment: covered; the radius grows from 8 to 16 px with pressure 0.5 → 1.0.
  EXPECT_EQ(raster->at(100, 50), Coverage::kInner);
  EXPECT_NE(raster->at(45, 50 - 7), Coverage::kNone);
  EXPECT_EQ(raster->at(45, 50 - 9), Coverage::kNone);
  EXPECT_NE(raster->at(155, 50 - 15), Coverage::kNone);
  EXPECT_EQ(raster->max_outer_radius_px(), 16.0);
}

TEST(StrokeRaster, StrokeOffScreenIsEmptyButValid) {
  auto r = request_for(core::Projection::kOrthographic, {64, 64, 32}, {64, 64});
  r.points = {{{1.9, 1.9}, 0.5}};
  auto raster = rasterize_stroke(r);
  ASSERT_TRUE(raster.ok());
  EXPECT_TRUE(raster->empty());
}

TEST(StrokeRaster, InvalidRequestIsAnError) {
  auto r = request_for(core::Projection::kOrthographic, {64, 64, 32}, {64, 64});
  auto raster = rasterize_stroke(r);  // no points
  ASSERT_FALSE(raster.ok());
  EXPECT_EQ(raster.error().code, core::ErrorCode::kInvalidArgument);
}

// make_ray of shaders/ray_setup.glsl, for pixel centres with y up (GL).
void make_ray(const ViewProjection& v, glm::dvec2 pixel_gl, glm::dvec3& origin, glm::dvec3& dir) {
  const glm::dvec2 ndc = pixel_gl / glm::dvec2(v.viewport().width, v.viewport().height) * 2.0 - 1.0;
  if (v.perspective()) {
    origin = v.eye();
    dir = glm::normalize(v.forward() + v.right() * (ndc.x * v.half_view().x) + v.up() * (ndc.y * v.half_view().y));
  } else {
    origin = v.eye() + v.right() * (ndc.x * v.half_view().x) + v.up() * (ndc.y * v.half_view().y);
    dir = v.forward();
  }
}

class ProjectionInvertsRays : public ::testing::TestWithParam<core::Projection> {};

TEST_P(ProjectionInvertsRays, PointsOnAPixelRayProjectToThatPixel) {
  const Viewport vp{160, 120};
  core::Camera cam = core::standard_camera(core::StandardView::kFront, {50, 40, 30}, 160.0 / 120.0, GetParam());
  core::orbit(cam, 0.4, -0.3);
  const ViewProjection view(cam, vp);
  for (glm::dvec2 px : {glm::dvec2{10.5, 20.5}, glm::dvec2{80.0, 60.0}, glm::dvec2{159.5, 0.5}}) {
    glm::dvec3 o;
    glm::dvec3 d;
    make_ray(view, {px.x, vp.height - px.y}, o, d);  // top-left pixel → GL bottom-up
    for (double t : {20.0, 60.0, 150.0}) {
      auto p = view.to_pixel(o + t * d);
      ASSERT_TRUE(p.has_value());
      EXPECT_NEAR(p->x, px.x, 1e-9);
      EXPECT_NEAR(p->y, px.y, 1e-9);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Both, ProjectionInvertsRays,
                         ::testing::Values(core::Projection::kOrthographic, core::Projection::kPerspective));

TEST(ViewProjection, TopViewMapsImageRowsToVoxelRows) {
  // standard_camera(kTop): columns follow +x, rows follow +y, so the voxel grid looks like the image.
  const VolumeFrame frame{{64, 64, 8}, {1, 1, 1}};
  const Viewport vp{64, 64};
  const auto cam = core::standard_camera(core::StandardView::kTop, frame.extent_um(), 1.0,
                                         core::Projection::kOrthographic, 1.0);
  const ViewProjection view(cam, vp);
  auto p = view.to_pixel(frame.voxel_center({10, 50, 3}));
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x, 10.5, 1e-9);
  EXPECT_NEAR(p->y, 50.5, 1e-9);
}

TEST(ViewProjection, PointsBehindAPerspectiveEyeDoNotProject) {
  const auto cam = core::standard_camera(core::StandardView::kTop, {64, 64, 32}, 1.0, core::Projection::kPerspective);
  const ViewProjection view(cam, {64, 64});
  EXPECT_FALSE(view.to_pixel(cam.eye() - cam.forward() * 5.0).has_value());
  EXPECT_TRUE(view.to_pixel(cam.target).has_value());
}

TEST(EffectiveIterations, GrowWithBrushSizeAndStayBounded) {
  const VolumeFrame frame{{64, 64, 32}, {0.5, 0.5, 2.0}};
  const auto cam = core::standard_camera(core::StandardView::kTop, frame.extent_um(), 1.0,
                                         core::Projection::kOrthographic, 1.0);
  const ViewProjection view(cam, {64, 64});  // 0.5 µm per pixel = 1 voxel per pixel
  BrushSettings b;
  EXPECT_EQ(effective_iterations(b, 30.0, view, frame), 60);
  EXPECT_EQ(effective_iterations(b, 2.0, view, frame), 10);
  EXPECT_EQ(effective_iterations(b, 2048.0, view, frame), kMaxIterations);
  b.scale_iterations_with_size = false;
  EXPECT_EQ(effective_iterations(b, 30.0, view, frame), 10);
}

class BrickCulling : public ::testing::TestWithParam<core::Projection> {};

TEST_P(BrickCulling, KeepsEveryBrickWithACoveredVoxelAndDropsMost) {
  const VolumeFrame frame{{48, 40, 24}, {1.0, 1.0, 2.0}};
  const Viewport vp{96, 80};
  StrokeRequest r;
  r.viewport = vp;
  r.camera = core::standard_camera(core::StandardView::kFront, frame.extent_um(), 96.0 / 80.0, GetParam());
  core::orbit(r.camera, 0.5, 0.3);
  r.brush.inner_radius_px = 3;
  r.brush.outer_radius_px = 6;
  r.points = {{{0.3, 0.4}, 0.5}, {{0.45, 0.5}, 0.5}};
  r.clip_planes = {ClipPlane{{1, 0, 0}, 10.0}};  // x >= -10 µm
  auto raster = rasterize_stroke(r);
  ASSERT_TRUE(raster.ok());
  const ViewProjection view(r.camera, vp);
  const auto bricks = bricks_under_stroke(frame, view, *raster, r.clip_planes);
  const glm::ivec3 grid = brick_grid(frame.dims);
  std::vector<bool> kept(static_cast<std::size_t>(grid.x * grid.y * grid.z), false);
  for (auto b : bricks) kept[static_cast<std::size_t>(((b.z / 8) * grid.y + b.y / 8) * grid.x + b.x / 8)] = true;
  std::size_t covered = 0;
  for (int z = 0; z < frame.dims.z; ++z) {
    for (int y = 0; y < frame.dims.y; ++y) {
      for (int x = 0; x < frame.dims.x; ++x) {
        const glm::dvec3 w = frame.voxel_center({x, y, z});
        if (!inside_clip(r.clip_planes, w)) continue;
        auto p = view.to_pixel(w);
        if (!p) continue;
        const int px = static_cast<int>(std::floor(p->x));
        const int py = static_cast<int>(std::floor(p->y));
        if (px < 0 || py < 0 || px >= vp.width || py >= vp.height) continue;
        if (raster->at(px, py) == Coverage::kNone) continue;
        ++covered;
        EXPECT_TRUE(kept[static_cast<std::size_t>(((z / 8) * grid.y + y / 8) * grid.x + x / 8)]) << x << "," << y << "," << z;
      }
    }
  }
  EXPECT_GT(covered, 0u);
  EXPECT_LT(bricks.size(), kept.size() / 2) << "culling kept most bricks";
}

INSTANTIATE_TEST_SUITE_P(Both, BrickCulling,
                         ::testing::Values(core::Projection::kOrthographic, core::Projection::kPerspective));

TEST(BrickCulling, ClipPlanesDropWholeBricks) {
  const VolumeFrame frame{{32, 32, 32}, {1, 1, 1}};
  EXPECT_EQ(bricks_inside_clip(frame, {}).size(), 64u);
  // Keep z >= 0 (the upper half of the box centred at the origin).
  EXPECT_EQ(bricks_inside_clip(frame, {ClipPlane{{0, 0, 1}, 0.0}}).size(), 32u);
}

}  // namespace
}  // namespace fluocast::segment

namespace fluocast::segment {
namespace {

TEST(StrokeRaster, HugeViewsUseCoarseTilesAndStayConservative) {
  StrokeRequest r;
  r.viewport = {8192, 8192};
  r.camera = core::standard_camera(core::StandardView::kTop, {64, 64, 32}, 1.0, core::Projection::kOrthographic);
  r.brush.inner_radius_px = 2;
  r.brush.outer_radius_px = 3;
  r.points = {{{0.5, 0.5}, 0.5}};
  auto raster = rasterize_stroke(r);
  ASSERT_TRUE(raster.ok());
  EXPECT_EQ(raster->tile_px(), 8);
  EXPECT_TRUE(raster->any_covered(4096, 4096, 4096, 4096));
  EXPECT_TRUE(raster->any_covered(4090, 4090, 4091, 4091));  // same tile as covered pixels: may say yes
  EXPECT_FALSE(raster->any_covered(0, 0, 4000, 4000));
  auto small = request_for(core::Projection::kOrthographic, {64, 64, 32}, {640, 480});
  small.points = {{{0.5, 0.5}, 0.5}};
  auto fine = rasterize_stroke(small);
  ASSERT_TRUE(fine.ok());
  EXPECT_EQ(fine->tile_px(), 1);
}

}  // namespace
}  // namespace fluocast::segment
