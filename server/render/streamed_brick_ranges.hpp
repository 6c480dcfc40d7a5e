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

// The exact cells (streamed_cell_min_max's, of `cell_size` over `volume`) whose reach lies inside a
// brick's texture box: the cells over its core. Computed where the box's bytes are read (the
// brick loader's threads), carried with the brick and written into the channel's cells when it
// is uploaded (apply_brick_cells: a copy).
struct BrickCells {
  int cell_size = 0;
  glm::ivec3 first{0};  // the first cell
  glm::ivec3 count{0};  // cells per axis (0: none)
  std::vector<float> min_max;  // (min, max) per cell, x fastest
  std::size_t byte_size() const { return min_max.size() * sizeof(float); }
};
// `bytes`: the box [tex_lo, tex_lo + tex_size) x fastest, floats mapped like the upload
// (BrickCache's host copy). None when `bytes` is not the box's size.
BrickCells exact_brick_cells(const core::Volume& volume, int cell_size, glm::ivec3 tex_lo, glm::ivec3 tex_size,
                             std::span<const std::byte> bytes);
// Their bytes, before the box is read (the host budget reserves them with the brick).
std::size_t exact_brick_cells_bytes(glm::ivec3 dims, int cell_size, glm::ivec3 tex_lo, glm::ivec3 tex_size);
// Writes `cells` into `min_max` (`cell_dims` cells of `cell_size`); nothing when the sizes differ.
void apply_brick_cells(std::vector<float>& min_max, glm::ivec3 cell_dims, int cell_size, const BrickCells& cells);

// Both in one (tests): makes exact the cells of `min_max` over `brick`'s core from its box's `bytes`.
void exact_cells_from_brick(std::vector<float>& min_max, glm::ivec3 cell_dims, int cell_size, const core::Volume& volume,
                            const Brick& brick, std::span<const std::byte> bytes);

}  // namespace fluocast::render
