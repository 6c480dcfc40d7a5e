#include "core/camera.hpp"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace fluocast::core {

glm::dvec3 Camera::forward() const { return glm::normalize(orientation * glm::dvec3(0, 0, -1)); }
glm::dvec3 Camera::up() const { return glm::normalize(orientation * glm::dvec3(0, 1, 0)); }
glm::dvec3 Camera::right() const { return glm::normalize(orientation * glm::dvec3(1, 0, 0)); }
glm::dvec3 Camera::eye() const { return target - forward() * distance; }

glm::dmat4 view_matrix(const Camera& camera) {
  return glm::lookAt(camera.eye(), camera.target, camera.up());
}

glm::dmat4 projection_matrix(const Camera& camera, double aspect, double near_plane, double far_plane) {
  if (camera.projection == Projection::kPerspective) {
    return glm::perspective(glm::radians(camera.fov_y_deg), aspect, near_plane, far_plane);
  }
  const double half_h = camera.ortho_height_um * 0.5;
  const double half_w = half_h * aspect;
  return glm::ortho(-half_w, half_w, -half_h, half_h, near_plane, far_plane);
}

double view_height_at_target(const Camera& camera) {
  if (camera.projection == Projection::kPerspective) {
    return 2.0 * camera.distance * std::tan(glm::radians(camera.fov_y_deg) * 0.5);
  }
  return camera.ortho_height_um;
}

namespace {
// Camera basis (right, up, back) as world vectors -> quaternion.
glm::dquat basis_to_quat(glm::dvec3 right, glm::dvec3 up, glm::dvec3 back) {
  glm::dmat3 m(right, up, back);
  return glm::normalize(glm::quat_cast(m));
}
}  // namespace

Camera standard_camera(StandardView view, glm::dvec3 extent, double aspect, Projection projection, double margin) {
  // forward: the viewing direction; up: image-up in world.
  glm::dvec3 forward{0, 0, 1};
  glm::dvec3 up{0, -1, 0};
  double width = extent.x;
  double height = extent.y;
  double depth = extent.z;
  switch (view) {
    case StandardView::kTop: forward = {0, 0, 1}; up = {0, -1, 0}; width = extent.x; height = extent.y; depth = extent.z; break;
    case StandardView::kBottom: forward = {0, 0, -1}; up = {0, -1, 0}; width = extent.x; height = extent.y; depth = extent.z; break;
    case StandardView::kFront: forward = {0, 1, 0}; up = {0, 0, -1}; width = extent.x; height = extent.z; depth = extent.y; break;
    case StandardView::kBack: forward = {0, -1, 0}; up = {0, 0, -1}; width = extent.x; height = extent.z; depth = extent.y; break;
    case StandardView::kLeft: forward = {1, 0, 0}; up = {0, 0, -1}; width = extent.y; height = extent.z; depth = extent.x; break;
    case StandardView::kRight: forward = {-1, 0, 0}; up = {0, 0, -1}; width = extent.y; height = extent.z; depth = extent.x; break;
  }
  const glm::dvec3 back = -forward;
  const glm::dvec3 right = glm::cross(up, back);
  Camera camera;
  camera.projection = projection;
  camera.orientation = basis_to_quat(right, up, back);
  camera.target = glm::dvec3(0.0);
  const double needed_height = std::max(height, width / std::max(aspect, 1e-6)) * margin;
  camera.ortho_height_um = needed_height;
  const double half_fov = glm::radians(camera.fov_y_deg) * 0.5;
  // Perspective: the front face of the box must fit, so add half the depth.
  camera.distance = needed_height * 0.5 / std::tan(half_fov) + depth * 0.5;
  return camera;
}

void orbit(Camera& camera, double yaw, double pitch) {
  // Yaw about the camera's up, pitch about its right: a trackball that never flips at the poles.
  const glm::dquat yaw_q = glm::angleAxis(-yaw, camera.up());
  const glm::dquat pitch_q = glm::angleAxis(-pitch, camera.right());
  camera.orientation = glm::normalize(pitch_q * yaw_q * camera.orientation);
}

void pan(Camera& camera, double dx_fraction, double dy_fraction) {
  const double h = view_height_at_target(camera);
  camera.target += (-dx_fraction * camera.right() + dy_fraction * camera.up()) * h;
}

void zoom(Camera& camera, double factor) {
  factor = std::clamp(factor, 1e-3, 1e3);
  if (camera.projection == Projection::kPerspective) {
    camera.distance = std::max(camera.distance / factor, 1e-6);
  } else {
    camera.ortho_height_um = std::max(camera.ortho_height_um / factor, 1e-6);
  }
}

}  // namespace fluocast::core
