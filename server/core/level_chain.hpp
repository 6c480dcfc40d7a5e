#pragma once
// The 2x resolution chain of a channel (issue #9 p2), without GL: the per-axis factors, the box
// average one level down, the plan of every level's size, and a builder that makes the coarse
// levels of a channel from boxes of its base voxels as they are read. It sits in core so a
// reader's open pass (io) and the renderer's pyramids (render) make the same levels, voxel for
// voxel, and io never depends on render.
#include <cstddef>
#include <memory>
#include <vector>

#include <glm/vec3.hpp>

#include "core/volume.hpp"

namespace fluocast::core {

// Per-axis factors (1 or 2) for the level below one with these voxel sizes and dims: an axis is
// halved unless its voxel is already at least twice the finest one (anisotropy).
glm::ivec3 pyramid_factors(glm::dvec3 voxel_um, glm::ivec3 dims);

// One level down: box average over each factor block (blocks clipped at the far border), rounded
// to nearest for integer types, non-finite floats left out; dims = ceil(dims / factor); spacing
// keeps the box extent. Null for a streamed volume (no voxels in memory).
std::shared_ptr<Volume> downsample_volume(const Volume& volume, glm::ivec3 factor);

// Every level build_pyramid makes for a channel of `dims` and `spacing_um` ([0] = the base), and
// the first one kept: the finest level such that it and all coarser ones, for `channels`
// channels of `type`, fit `kept_bytes` (0: none fits).
struct LevelChainPlan {
  std::vector<glm::ivec3> dims;
  std::vector<glm::dvec3> spacing;
  std::vector<glm::ivec3> factors;  // factors[l]: from level l - 1 to level l (factors[0] = 1)
  int first_kept = 0;
  std::size_t kept_bytes = 0;  // levels first_kept.. together, all channels
  glm::ivec3 block{1};         // base voxels per voxel of level first_kept
};
LevelChainPlan plan_level_chain(glm::ivec3 dims, glm::dvec3 spacing_um, DataType type, int channels,
                                std::size_t kept_bytes, int min_side = 32, int max_levels = 8);

// Makes the kept levels of one channel from its base read in boxes. Every box must start on a
// multiple of plan.block (its far side may be clipped by the base); each is box-averaged down to
// the first kept level and copied in, so every average covers exactly the voxels of the pyramid
// made from the whole channel in memory (same blocks, same order, same rounding).
class ChannelLevelBuilder {
 public:
  // plan.first_kept must be > 0.
  ChannelLevelBuilder(const LevelChainPlan& plan, DataType type);

  // `box`: the base voxels [origin, origin + box.dims()). Returns the bytes it held while
  // averaging (the box's averaged copies), for working-memory accounting.
  std::size_t add_box(glm::ivec3 origin, const Volume& box);

  // The levels, index = level: [0] and the levels finer than first_kept null, the first kept one
  // as filled, the coarser ones averaged from it in memory. `significant_bits`: the base's.
  std::vector<std::shared_ptr<Volume>> finish(int significant_bits);

 private:
  LevelChainPlan plan_;
  std::shared_ptr<Volume> kept_;
};

}  // namespace fluocast::core
