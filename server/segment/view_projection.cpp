#include "segment/view_projection.hpp"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

namespace fluocast::segment {

ViewProjection::ViewProjection(const core::Camera& camera, Viewport viewport) : viewport_(viewport) {
  perspective_ = camera.projection == core::Projection::kPerspective;
  eye_ = camera.eye();
  right_ = camera.right();
  up_ = camera.up();
  forward_ = camera.forward();
  const double aspect = static_cast<double>(std::max(viewport.width, 1)) / std::max(viewport.height, 1);
  if (perspective_) {
    const double t = std::tan(glm::radians(camera.fov_y_deg) * 0.5);
    half_view_ = {t * aspect, t};
  } else {
    const double half_h = camera.ortho_height_um * 0.5;
    half_view_ = {half_h * aspect, half_h};
  }
  um_per_pixel_ = core::view_height_at_target(camera) / std::max(viewport.height, 1);
}

std::optional<glm::dvec2> ViewProjection::to_pixel(glm::dvec3 world) const {
  const glm::dvec3 d = world - eye_;
  glm::dvec2 ndc{glm::dot(d, right_), glm::dot(d, up_)};
  if (perspective_) {
    const double z = glm::dot(d, forward_);
    if (!(z > kMinPerspectiveDepthUm)) return std::nullopt;
    ndc /= z * half_view_;
  } else {
    ndc /= half_view_;
  }
  return glm::dvec2{(ndc.x + 1.0) * 0.5 * viewport_.width, (1.0 - ndc.y) * 0.5 * viewport_.height};
}

double ViewProjection::um_per_pixel_at_target() const { return um_per_pixel_; }

int effective_iterations(const BrushSettings& brush, double max_outer_radius_px, const ViewProjection& view,
                         const VolumeFrame& frame) {
  double n = brush.iterations;
  if (brush.scale_iterations_with_size) {
    const double finest = std::max(std::min({frame.spacing_um.x, frame.spacing_um.y, frame.spacing_um.z}), 1e-9);
    const double outer_voxels = max_outer_radius_px * view.um_per_pixel_at_target() / finest;
    if (std::isfinite(outer_voxels)) n = std::max(n, std::ceil(2.0 * outer_voxels));
    else n = kMaxIterations;
  }
  return static_cast<int>(std::clamp(n, 0.0, static_cast<double>(kMaxIterations)));
}

}  // namespace fluocast::segment
