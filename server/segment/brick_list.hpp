#pragma once
// Which 8³ bricks of the volume a stroke can touch. A brick is kept when the screen rectangle
// around its projected corners meets a covered pixel and no clip plane cuts it away entirely; the
// test is conservative (a kept brick may hold no affected voxel, a dropped one holds none), so the
// GPU passes only visit the outer region's bricks.
#include <vector>

#include <glm/vec3.hpp>

#include "segment/brush.hpp"
#include "segment/stroke_raster.hpp"
#include "segment/view_projection.hpp"

namespace fluocast::segment {

inline constexpr int kBrickSize = 8;  // = the compute shaders' local size on each axis

glm::ivec3 brick_grid(glm::ivec3 dims);

// Brick origins (voxel coordinates) the stroke reaches.
std::vector<glm::ivec3> bricks_under_stroke(const VolumeFrame& frame, const ViewProjection& view,
                                            const StrokeRaster& raster, const std::vector<ClipPlane>& clip_planes);
// Every brick not cut away by the clip planes (batch growth from 3D seeds).
std::vector<glm::ivec3> bricks_inside_clip(const VolumeFrame& frame, const std::vector<ClipPlane>& clip_planes);

// Whether a world point passes all clip planes (the same test the shaders do per voxel).
bool inside_clip(const std::vector<ClipPlane>& clip_planes, glm::dvec3 world);

}  // namespace fluocast::segment
