#pragma once
// GPU copies of timepoint channels as 3D textures (SPEC §1: u8 -> R8, u16 -> R16 normalized,
// f32 -> R32F), uploaded once per Timepoint and reused while that Timepoint is alive. Keyed by
// the Timepoint's identity; an entry holds only a weak_ptr, so it never keeps host data alive and
// is evicted once the Timepoint is gone, or least-recently-used first when over the byte budget.
// GL thread only.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <unordered_map>
#include <vector>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "gpu/gl_objects.hpp"

namespace fluocast::render {

// How float voxels reach the GPU: NaN and -Inf as 0, +Inf as `max_finite` (the CPU twin mirrors it).
inline float finite_voxel(float v, float max_finite) {
  if (std::isnan(v)) return 0.0f;
  if (std::isinf(v)) return v > 0.0f ? max_finite : 0.0f;
  return v;
}

// Voxels per occupancy brick edge (empty-space skipping): the coarsest grid, for large volumes.
inline constexpr int kBrickSize = 8;
// Finer occupancy grids skip more of the empty space around thin structures (neurites: 44% of the
// 8³ bricks, 30% of the 4³, 21% of the 2³ bricks of the demo are occupied), but cost host memory
// (2 floats per brick) and per-cast CPU work (the grid is rebuilt for every cast from the TFs).
inline constexpr std::size_t kMaxOccupancyBricks = std::size_t{1} << 18;
// The finest brick edge of 2, 4 and kBrickSize whose grid over `dims` has at most
// kMaxOccupancyBricks bricks (kBrickSize when none does).
int occupancy_brick_size(glm::ivec3 dims);

// One channel on the GPU: the volume texture, plus (host side) per brick of brick_size³ voxels the
// min and max stored value (normalized like the texture) of every voxel trilinear filtering can
// read from inside that brick; the renderer turns them into an occupancy grid per frame.
struct ChannelTexture {
  gpu::Texture volume;
  std::vector<float> brick_min_max;  // (min, max) per brick, x fastest
  glm::ivec3 brick_dims{0};
  int brick_size = kBrickSize;
  std::uint64_t revision = 0;  // unique per upload (0: unknown), what cached occupancy grids are built from
};

// Brick min/max of one volume (exposed for tests): bricks(b) covers voxels [Bb, Bb + B] per axis
// for brick edge B = brick_size. `cancelled` (a worker's: BrickOccupancy) is asked once per z
// slice; when it says true the result is empty (and `brick_dims` 0).
std::vector<float> brick_min_max(const core::Volume& volume, int brick_size, glm::ivec3& brick_dims,
                                 const std::function<bool()>& cancelled = {});

class VolumeTextureCache {
 public:
  explicit VolumeTextureCache(std::size_t budget_bytes) : budget_bytes_(budget_bytes) {}

  // One texture per channel of `timepoint` (uploading any that are missing), or an error when
  // a volume is too large for the GL limits.
  core::Result<const std::vector<ChannelTexture>*> textures(const std::shared_ptr<const core::Timepoint>& timepoint);

  // Drops entries whose Timepoint has expired, then least-recently-used ones above the budget
  // (never `keep`, the one in use).
  void evict(const core::Timepoint* keep);
  // Drops expired entries, then least-recently-used ones (never `keep`) until at most `limit`
  // bytes stay.
  void trim(std::size_t limit, const core::Timepoint* keep);
  // The render thread shares one GPU budget between these textures and bricks (0 = unlimited).
  void set_budget(std::size_t bytes) { budget_bytes_ = bytes; }
  // Bytes textures(timepoint) would upload now (0 when it is resident).
  std::size_t missing_bytes(const core::Timepoint& timepoint) const;

  std::size_t bytes() const { return bytes_; }
  std::size_t entries() const { return entries_.size(); }
  std::uint64_t uploads() const { return uploads_; }
  std::uint64_t evictions() const { return evictions_; }

 private:
  struct Entry {
    std::weak_ptr<const core::Timepoint> owner;
    std::vector<ChannelTexture> textures;
    std::size_t bytes = 0;
    std::uint64_t last_use = 0;
  };
  void erase(std::unordered_map<const core::Timepoint*, Entry>::iterator it);

  std::size_t budget_bytes_;  // 0 = unlimited
  std::unordered_map<const core::Timepoint*, Entry> entries_;
  std::size_t bytes_ = 0;
  std::uint64_t clock_ = 0;
  std::uint64_t uploads_ = 0;
  std::uint64_t evictions_ = 0;
};

}  // namespace fluocast::render
