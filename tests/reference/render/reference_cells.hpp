#pragma once
// CPU twin of the occupancy cells (render/volume_texture_cache.hpp brick_min_max, and the streamed
// cells derived from a range grid, render/streamed_brick_ranges.hpp), written independently from the
// shader's side: a sample at voxel coordinate v lies in cell floor((v - 0.5) / B) and trilinear
// filtering there reads voxels floor(v - 0.5) and the one after, clamped to the volume; so cell b
// reads voxels [B*b, B*(b + 1)] per axis. Per cell the min and max of those voxels, gathered cell by
// cell, as the GPU sees them: u8/u16 normalized, float NaN and -Inf as 0, +Inf as the max finite.
#include <vector>

#include <glm/vec3.hpp>

#include "core/volume.hpp"

namespace fluocast::reference {

struct ReferenceCells {
  glm::ivec3 dims{0};
  std::vector<double> lo, hi;  // per cell, x fastest
};

ReferenceCells reference_cells(const core::Volume& volume, int cell_size);

}  // namespace fluocast::reference
