#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <glm/gtc/matrix_transform.hpp>

#include "core/camera.hpp"

namespace fluocast::core {
namespace {

glm::dvec3 project(const Camera& camera, double aspect, glm::dvec3 world) {
  const glm::dvec4 clip = projection_matrix(camera, aspect, 0.1, 1e4) * view_matrix(camera) * glm::dvec4(world, 1.0);
  return glm::dvec3(clip) / clip.w;
}

TEST(Camera, TopViewMapsXToRightAndYDown) {
  const glm::dvec3 extent{102.4, 51.2, 76.8};
  const Camera camera = standard_camera(StandardView::kTop, extent, 2.0, Projection::kOrthographic, 1.0);
  EXPECT_NEAR(glm::length(camera.forward() - glm::dvec3(0, 0, 1)), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(camera.right() - glm::dvec3(1, 0, 0)), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(camera.up() - glm::dvec3(0, -1, 0)), 0.0, 1e-12);
  // margin 1 and matching aspect: the box corners land exactly on the NDC corners.
  const glm::dvec3 corner = project(camera, 2.0, {51.2, 25.6, 0.0});
  EXPECT_NEAR(corner.x, 1.0, 1e-9);
  EXPECT_NEAR(corner.y, -1.0, 1e-9);  // +y world is image-down
}

TEST(Camera, FitKeepsWholeBoxVisibleInEveryStandardView) {
  const glm::dvec3 extent{100.0, 60.0, 20.0};
  for (auto view : {StandardView::kTop, StandardView::kBottom, StandardView::kFront, StandardView::kBack,
                    StandardView::kLeft, StandardView::kRight}) {
    for (auto projection : {Projection::kOrthographic, Projection::kPerspective}) {
      for (double aspect : {0.5, 1.0, 1.7}) {
        const Camera camera = standard_camera(view, extent, aspect, projection);
        for (int i = 0; i < 8; ++i) {
          const glm::dvec3 corner{(i & 1 ? 0.5 : -0.5) * extent.x, (i & 2 ? 0.5 : -0.5) * extent.y,
                                  (i & 4 ? 0.5 : -0.5) * extent.z};
          const glm::dvec3 ndc = project(camera, aspect, corner);
          EXPECT_LE(std::abs(ndc.x), 1.0 + 1e-9);
          EXPECT_LE(std::abs(ndc.y), 1.0 + 1e-9);
        }
      }
    }
  }
}

TEST(Camera, OrbitPreservesDistanceAndOrthonormalBasis) {
  Camera camera = standard_camera(StandardView::kFront, {50, 50, 50}, 1.0, Projection::kPerspective);
  camera.target = {3, -2, 1};
  const double distance = camera.distance;
  for (int i = 0; i < 1000; ++i) orbit(camera, 0.013 * (i % 7), -0.021 * (i % 5));
  EXPECT_NEAR(glm::length(camera.eye() - camera.target), distance, 1e-9);
  EXPECT_NEAR(glm::dot(camera.forward(), camera.up()), 0.0, 1e-9);
  EXPECT_NEAR(glm::dot(camera.forward(), camera.right()), 0.0, 1e-9);
  EXPECT_NEAR(glm::length(camera.orientation), 1.0, 1e-12);
}

TEST(Camera, OrbitYawAboutUpRotatesForward) {
  Camera camera = standard_camera(StandardView::kTop, {10, 10, 10}, 1.0, Projection::kOrthographic);
  const glm::dvec3 up = camera.up();
  orbit(camera, std::numbers::pi / 2, 0.0);
  EXPECT_NEAR(glm::length(camera.up() - up), 0.0, 1e-9);  // yaw keeps the up axis
  EXPECT_NEAR(std::abs(glm::dot(camera.forward(), glm::dvec3(0, 0, 1))), 0.0, 1e-9);
}

TEST(Camera, PanMovesTargetInViewPlaneAndZoomScales) {
  Camera camera = standard_camera(StandardView::kTop, {100, 100, 10}, 1.0, Projection::kOrthographic, 1.0);
  const double h = camera.ortho_height_um;
  pan(camera, 0.5, 0.0);
  EXPECT_NEAR(camera.target.x, -0.5 * h, 1e-9);  // dragging right moves the scene right
  EXPECT_NEAR(camera.target.z, 0.0, 1e-12);
  zoom(camera, 2.0);
  EXPECT_NEAR(camera.ortho_height_um, h / 2.0, 1e-9);
  Camera persp = standard_camera(StandardView::kTop, {100, 100, 10}, 1.0, Projection::kPerspective);
  const double d = persp.distance;
  zoom(persp, 4.0);
  EXPECT_NEAR(persp.distance, d / 4.0, 1e-9);
  zoom(persp, 0.0);  // clamped, never zero or negative
  EXPECT_GT(persp.distance, 0.0);
}

}  // namespace
}  // namespace fluocast::core
