#pragma once
// A pyramid for streamed channels (core::Volume::streamed, issue #9 p2): the levels are built by
// reading the base through its VoxelSource in bounded boxes aligned to the levels' 2x blocks, each
// box box-averaged down to the first level that is kept, so no level above it is ever whole in
// memory. The levels equal build_pyramid's on the same data read into memory (same factors,
// same blocks, same rounding, voxel for voxel).
//
// Memory: the kept levels of one timepoint (every channel) fit `kept_bytes`; the finest levels
// that do not fit are not kept (null in LevelPyramid::levels; level_for_footprint uses the next
// coarser kept level instead):
// streaming them instead would read 2^k base voxels per voxel drawn, slower than drawing level 0
// in bricks, and a copy on disk is not ours to write. Working memory: one box of base voxels
// (box_bytes, or one read granule times the factors when that is larger) plus its averaged copies
// (at most as much again).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <glm/vec3.hpp>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "render/level_pyramid.hpp"

namespace fluocast::render {

// The levels build_pyramid would make for a timepoint whose channels are `base`: dims and spacing
// per level ([0] = the base), the factors from each level to the next, and the first one kept.
struct StreamedPyramidPlan {
  std::vector<glm::ivec3> dims;
  std::vector<glm::dvec3> spacing;
  std::vector<glm::ivec3> factors;  // factors[l]: from level l - 1 to level l (factors[0] = 1)
  int first_kept = 0;               // 0: not even the coarsest level fits (no pyramid)
  std::size_t kept_bytes = 0;       // levels first_kept.. together, all channels
  glm::ivec3 block{1};              // base voxels per voxel of level first_kept
};
StreamedPyramidPlan plan_streamed_pyramid(const core::Volume& base, int channels, const StreamedPyramidOptions& options);

struct StreamedPyramidStats {
  std::uint64_t boxes_read = 0;
  std::uint64_t bytes_read = 0;
  std::size_t peak_working_bytes = 0;  // base box plus its averaged copies, at most at once
  std::size_t kept_bytes = 0;
  int first_kept = 0;
  double build_ms = 0.0;
};

// Builds the pyramid of `base` (every channel streamed or dense, same dims) from its sources.
// levels[0] is null (the caller owns the base), levels below first_kept are null. `cancelled` is
// polled between boxes (the timepoint was dropped, the builder stops): kCancelled. A failed read
// is its error. `on_level`, when set, sees the pyramid so far after each level but the last.
core::Result<std::shared_ptr<LevelPyramid>> build_streamed_pyramid(
    const core::Timepoint& base, const StreamedPyramidOptions& options, const std::function<bool()>& cancelled = {},
    StreamedPyramidStats* stats = nullptr, const std::function<void(const LevelPyramid&)>& on_level = {});

}  // namespace fluocast::render
