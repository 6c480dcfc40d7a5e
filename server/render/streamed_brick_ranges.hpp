#pragma once
// Brick value ranges and occupancy cells of a streamed channel (core::Volume::streamed) before
// any brick is read: from the coarse range grid its reader kept at open (core::ValueRangeGrid),
// so the first frame already skips bricks, and empty space inside bricks, that are empty under
// the current thresholds (issue #9 p1).
#include <cstddef>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "core/volume.hpp"
#include "render/brick_layout.hpp"

namespace fluocast::render {

// Per brick, brick_value_ranges' units: the range of the grid cells its texture box touches
// (conservative: cells reach past the box), NaN/-Inf as 0 and +Inf as the channel's max like the
// upload; kUnknownBrickRange (never culled) for every brick when the source has no grid.
std::vector<float> streamed_brick_value_ranges(const core::Volume& volume, const BrickLayout& layout);

// The occupancy cell edge of a streamed channel: occupancy_brick_size(dims), as in-memory
// channels of those dims (a pass reads one grid), doubled while more than kMaxStreamedCells cells
// would cover it (16 MiB of cells; 2048x2048x256 still gets 8^3-voxel cells): a streamed channel
// may be far larger than any in memory.
inline constexpr std::size_t kMaxStreamedCells = std::size_t{1} << 21;
int streamed_cell_size(glm::ivec3 dims);

// brick_min_max's cells (volume_texture_cache.hpp: cell b of `cell_size` voxels holds the range
// of voxels [cell_size*b, cell_size*(b+1)] per axis, every voxel filtering reads from it, in
// brick_value_ranges' units) from the grid: per cell the range of the grid cells that reach
// touches, non-finite floats mapped as above. A superset of the exact range, so a cell empty
// here is empty. Empty (and `cell_dims` 0) when the source has no grid.
std::vector<float> streamed_cell_min_max(const core::Volume& volume, int cell_size, glm::ivec3& cell_dims);

// Makes exact the cells of `min_max` (streamed_cell_min_max's: `cell_dims` cells of `cell_size`
// over `volume`) whose reach lies inside `brick`'s texture box, from the box's voxels `bytes`
// (x fastest, floats mapped like the upload: BrickCache's host copy): the cells over its core.
// Other cells are left alone; nothing is set when `bytes` is not the box's size.
void exact_cells_from_brick(std::vector<float>& min_max, glm::ivec3 cell_dims, int cell_size, const core::Volume& volume,
                            const Brick& brick, std::span<const std::byte> bytes);

}  // namespace fluocast::render
