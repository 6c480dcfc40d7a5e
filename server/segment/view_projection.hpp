#pragma once
// Maps world points (µm, dataset box centred at the origin) to viewport pixels exactly as the
// renderer's rays are set up (shaders/ray_setup.glsl): the inverse of make_ray. A screen disk thus
// projects to a cylinder (orthographic) or a cone (perspective) through the volume.
#include <optional>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "core/camera.hpp"
#include "segment/brush.hpp"

namespace fluocast::segment {

// The dataset's voxel grid placed in world space. A frame may describe a sub-box of the dataset
// (the working box of a stroke on a bricked volume): `offset` is its first voxel in the dataset
// and `dataset_dims` the dataset's size (0 = the box is the whole dataset), so voxel centres keep
// their world positions.
struct VolumeFrame {
  glm::ivec3 dims{0};
  glm::dvec3 spacing_um{1.0};
  glm::ivec3 offset{0};
  glm::ivec3 dataset_dims{0};
  glm::dvec3 extent_um() const { return glm::dvec3(dims) * spacing_um; }
  glm::dvec3 dataset_extent_um() const {
    return glm::dvec3(dataset_dims.x > 0 ? dataset_dims : dims) * spacing_um;
  }
  // Centre of voxel (i,j,k) of this box.
  glm::dvec3 voxel_center(glm::ivec3 voxel) const {
    return (glm::dvec3(voxel + offset) + 0.5) * spacing_um - 0.5 * dataset_extent_um();
  }
};

class ViewProjection {
 public:
  ViewProjection(const core::Camera& camera, Viewport viewport);

  // Pixel coordinates with (0,0) the top-left corner of the view and y down; nullopt behind a
  // perspective eye.
  std::optional<glm::dvec2> to_pixel(glm::dvec3 world) const;
  // World size of one pixel at the camera target (both projections).
  double um_per_pixel_at_target() const;

  // Camera basis and half view, as the shaders take them.
  bool perspective() const { return perspective_; }
  glm::dvec3 eye() const { return eye_; }
  glm::dvec3 right() const { return right_; }
  glm::dvec3 up() const { return up_; }
  glm::dvec3 forward() const { return forward_; }
  // Orthographic: half width/height in µm; perspective: tan(fov/2)·aspect, tan(fov/2).
  glm::dvec2 half_view() const { return half_view_; }
  Viewport viewport() const { return viewport_; }

 private:
  bool perspective_ = false;
  glm::dvec3 eye_{0.0};
  glm::dvec3 right_{1, 0, 0};
  glm::dvec3 up_{0, 1, 0};
  glm::dvec3 forward_{0, 0, -1};
  glm::dvec2 half_view_{1.0};
  Viewport viewport_;
  double um_per_pixel_ = 1.0;
};

// Minimum depth in front of a perspective eye for a point to project (µm).
inline constexpr double kMinPerspectiveDepthUm = 1e-6;

// Diffusion iterations for a stroke: N, raised (when the brush asks) to twice the outer radius in
// voxels so the front can cross the whole outer disk; at most kMaxIterations.
int effective_iterations(const BrushSettings& brush, double max_outer_radius_px, const ViewProjection& view,
                         const VolumeFrame& frame);

}  // namespace fluocast::segment
