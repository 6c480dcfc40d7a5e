#pragma once
// Splitting a volume into bricks for rendering volumes larger than one 3D texture or than the GPU
// budget (plain data, no GL; unit-tested). Each brick owns the samples whose voxel coordinate
// falls in its core box [core_lo, core_hi) (continuous voxel units, voxel centres at i + 0.5), so
// every ray sample belongs to exactly one brick. Its texture stores the core plus an apron of
// kBrickApron voxels per side (clamped to the volume), enough for trilinear filtering and the
// central-difference gradients one voxel away: interpolation is seamless across brick borders and
// clamp-to-edge at the volume border behaves like the whole-volume texture.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "core/volume.hpp"

namespace fluocast::render {

inline constexpr int kBrickApron = 2;

struct Brick {
  glm::ivec3 index{0};    // position in the brick grid
  glm::ivec3 core_lo{0};  // voxels owned
  glm::ivec3 core_hi{0};
  glm::ivec3 tex_lo{0};   // voxels stored in its texture: core +- apron, inside the volume
  glm::ivec3 tex_hi{0};
  glm::ivec3 tex_size() const { return tex_hi - tex_lo; }
  std::size_t tex_voxels() const {
    const glm::ivec3 s = tex_size();
    return static_cast<std::size_t>(s.x) * static_cast<std::size_t>(s.y) * static_cast<std::size_t>(s.z);
  }
};

struct BrickLayout {
  glm::ivec3 dims{0};
  int core_size = 0;
  glm::ivec3 grid{0};
  std::vector<Brick> bricks;  // x fastest
};

BrickLayout make_brick_layout(glm::ivec3 dims, int core_size);

// The largest power-of-two core edge (>= 16) whose brick texture fits `max_texture_size` and whose
// bytes (per channel) are at most a quarter of `budget_bytes` (0 = no budget), so several bricks
// are resident at once; `forced` > 0 overrides (tests: many small bricks).
int choose_brick_core(glm::ivec3 dims, std::size_t bytes_per_voxel, int max_texture_size, std::size_t budget_bytes,
                      int forced);

// Whether a volume must be bricked: a side over the texture limit, or (with a budget) its
// channels together over the budget.
bool needs_bricking(glm::ivec3 dims, std::size_t bytes_per_voxel, int channels, int max_texture_size,
                    std::size_t budget_bytes);

// Front-to-back order of `bricks` (indices into layout.bricks) for a camera. Orthographic: by the
// brick centre's depth along `forward`; perspective: by the Manhattan distance in brick-grid units
// from the eye. Both are linear extensions of the grid's occlusion order. `eye_voxel`: the eye in
// voxel coordinates. Sorts `order` in place (reused storage: no allocation once sized).
void sort_front_to_back(const BrickLayout& layout, bool perspective, glm::vec3 eye_voxel, glm::vec3 forward_voxel,
                        std::vector<int>& order);

// Per brick: min and max of the normalized stored values its texture holds (u8/255, u16/65535,
// f32 raw with non-finite values as the GPU sees them), for skipping bricks that are empty under
// the current transfer function. Conservative: covers every voxel the brick's samples can read.
// A streamed volume (no voxels in memory) takes them from its reader's coarse range grid
// (streamed_brick_ranges.hpp; kUnknownBrickRange, never culled, without one); a brick read later
// refines its entry (BrickCache::acquire's read_range).
std::vector<float> brick_value_ranges(const core::Volume& volume, const BrickLayout& layout);
inline constexpr float kUnknownBrickRange[2] = {-3.0e38f, 3.0e38f};

// Min and max of a dense box of `type` values in brick_value_ranges' units (floats as stored:
// the caller maps non-finite values first).
std::array<float, 2> box_value_range(std::span<const std::byte> bytes, core::DataType type);

}  // namespace fluocast::render
