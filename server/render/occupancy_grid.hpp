#pragma once
// The grid an empty-space-skipping pass reads (issue #4 p7): per cell, 1 where some channel of the
// pass may be visible under its transfer function, from the fine cells of volume_texture_cache.hpp
// (brick_min_max). Used by the whole path (VolumeRenderer) and inside bricks (BrickOccupancy).
//
// A skip jumps to the first sample past an empty cell, so over cells shorter than the step it
// saves at most the sample it replaces, and on a software rasterizer (llvmpipe: SIMD lanes run
// both sides of a branch) the check costs about that much: on the 128x128x32 VTK comparison
// volume (83 % of its 2-voxel cells empty) skipping made MIP 1.5x and DVR 1.3-1.4x slower at
// steps of 2-6 voxels. There the grid is merged 2x per axis (a merged cell is empty when all its
// cells are: still exact) until a cell spans several samples along the finest axis, and a pass
// skips only when enough of the merged grid is empty (occupancy_grid.cpp). GPUs read the fine
// grid and skip wherever a cell is empty.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "render/frame_setup.hpp"

namespace fluocast::render {

struct OccupancyGrid {
  std::vector<std::uint8_t> cells;  // 1 = may be visible, x fastest (capacity kept)
  glm::ivec3 dims{0};
  int cell_size = 0;  // voxels per cell edge
  double empty_share() const;
};

// How a pass chooses its grid and whether it skips.
struct SkipRule {
  bool software = false;  // merge short cells, and skip only from min_empty_share on
  // Share of the merged grid (or of a brick's cells) that must be empty. A measured estimate:
  // see VolumeRenderer::Options::skip_empty_space.
  double min_empty_share = 0.0;
};

// The rule for GL_RENDERER `renderer` (a software rasterizer's, or a GPU's: skip wherever a cell is
// empty); `always` (tests counting skipped samples) gives the GPU rule everywhere.
SkipRule skip_rule_for(const char* renderer, bool always);

// Starts `grid` over `dims` cells of `cell_size` voxels, all empty.
void reset_occupancy(OccupancyGrid& grid, glm::ivec3 dims, int cell_size);
// Marks the cells where a channel with transfer function `tf` and per-cell (min, max) `min_max`
// (brick_min_max over grid.dims) may be visible.
void mark_visible(OccupancyGrid& grid, const GpuChannelTf& tf, const std::vector<float>& min_max);
// Under a software rule: merges `grid` 2x per axis while a cell spans fewer than a few samples of
// `step_um` along the finest axis (`finest_um` per voxel), to at most kMaxSkipCell voxels.
void fit_cells_to_step(OccupancyGrid& grid, const SkipRule& rule, float finest_um, float step_um,
                       std::vector<std::uint8_t>& scratch);
inline constexpr int kMaxSkipCell = 64;
// Whether a pass (or a brick: `empty` of `cells` of its part of the grid) should skip.
bool worth_skipping(const SkipRule& rule, std::size_t empty, std::size_t cells);

// What a pass's grid is built from: per cast channel the identity of its min/max cells and the part
// of its transfer function that transparent_range reads, and the step. A frame that changes none of
// it (the camera moved; a colour, the luminance or a 2D tone changed) reuses the grid and its
// texture instead of re-deriving every cell: 2 M cells per pass at 2048x2048x256.
struct OccupancyInputs {
  int count = 0;
  std::array<std::uint64_t, kMaxChannels> sources{};  // 0: unknown cells, never reused
  std::array<std::array<float, 7>, kMaxChannels> visibility{};
  float finest_um = 0.0f;
  float step_um = 0.0f;
  bool operator==(const OccupancyInputs&) const = default;
  void add(std::uint64_t source, const GpuChannelTf& tf);
  bool reusable_as(const OccupancyInputs& built) const;  // equal, and every source known
};

struct OccupancyCounts {
  std::uint64_t builds = 0;  // grids derived from min/max cells
  std::uint64_t reuses = 0;  // passes that kept the grid built from the same inputs
};

}  // namespace fluocast::render
