#include "segment/brick_list.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vector_relational.hpp>

namespace fluocast::segment {

glm::ivec3 brick_grid(glm::ivec3 dims) { return (dims + (kBrickSize - 1)) / kBrickSize; }

bool inside_clip(const std::vector<ClipPlane>& clip_planes, glm::dvec3 world) {
  for (const auto& c : clip_planes) {
    if (glm::dot(c.normal, world) + c.offset < 0.0) return false;
  }
  return true;
}

namespace {

// World corners of the box holding the voxel centres of one brick.
std::array<glm::dvec3, 8> brick_corners(const VolumeFrame& frame, glm::ivec3 origin) {
  const glm::ivec3 last = glm::min(origin + kBrickSize, frame.dims) - 1;
  const glm::dvec3 lo = frame.voxel_center(origin);
  const glm::dvec3 hi = frame.voxel_center(last);
  std::array<glm::dvec3, 8> corners;
  for (int i = 0; i < 8; ++i) {
    corners[i] = {(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z};
  }
  return corners;
}

bool clipped_away(const std::vector<ClipPlane>& clip_planes, const std::array<glm::dvec3, 8>& corners) {
  for (const auto& c : clip_planes) {
    bool all_outside = true;
    for (const auto& p : corners) {
      if (glm::dot(c.normal, p) + c.offset >= 0.0) { all_outside = false; break; }
    }
    if (all_outside) return true;
  }
  return false;
}

template <typename Keep>
std::vector<glm::ivec3> collect(const VolumeFrame& frame, Keep keep) {
  std::vector<glm::ivec3> bricks;
  const glm::ivec3 grid = brick_grid(frame.dims);
  for (int z = 0; z < grid.z; ++z) {
    for (int y = 0; y < grid.y; ++y) {
      for (int x = 0; x < grid.x; ++x) {
        const glm::ivec3 origin = glm::ivec3(x, y, z) * kBrickSize;
        if (keep(origin)) bricks.push_back(origin);
      }
    }
  }
  return bricks;
}

}  // namespace

std::vector<glm::ivec3> bricks_under_stroke(const VolumeFrame& frame, const ViewProjection& view,
                                            const StrokeRaster& raster, const std::vector<ClipPlane>& clip_planes) {
  if (raster.empty()) return {};
  return collect(frame, [&](glm::ivec3 origin) {
    const auto corners = brick_corners(frame, origin);
    if (clipped_away(clip_planes, corners)) return false;
    glm::dvec2 lo{1e300};
    glm::dvec2 hi{-1e300};
    int in_front = 0;
    for (const auto& c : corners) {
      const auto px = view.to_pixel(c);
      if (!px) continue;
      ++in_front;
      lo = glm::min(lo, *px);
      hi = glm::max(hi, *px);
    }
    if (in_front == 0) return false;
    if (in_front < 8) return true;  // straddles the eye plane: its projection is unbounded
    // One pixel of slack for the shaders' float projection.
    const double limit = 4.0 * kMaxViewportSide;
    lo = glm::clamp(lo, -limit, limit);
    hi = glm::clamp(hi, -limit, limit);
    return raster.any_covered(static_cast<int>(std::floor(lo.x)) - 1, static_cast<int>(std::floor(lo.y)) - 1,
                              static_cast<int>(std::floor(hi.x)) + 1, static_cast<int>(std::floor(hi.y)) + 1);
  });
}

std::vector<glm::ivec3> bricks_inside_clip(const VolumeFrame& frame, const std::vector<ClipPlane>& clip_planes) {
  return collect(frame, [&](glm::ivec3 origin) { return !clipped_away(clip_planes, brick_corners(frame, origin)); });
}

}  // namespace fluocast::segment
