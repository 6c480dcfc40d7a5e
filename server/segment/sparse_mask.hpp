#pragma once
// The selection mask of a streamed channel (issue #9 p5): a channel larger than the host budget
// cannot have a whole-size u8 mask beside it, so its mask is sparse — u8 bricks of kSparseBrick³
// allocated where a stroke wrote something, zero elsewhere, each with its MaskSums (statistics
// are a sum over bricks, never a scan of the volume).
//
// A SparseMask is immutable once built (frames, the session's copy and the history share it);
// an edit makes a new one that shares every untouched brick (copy on write by brick). It is a
// core::VoxelSource, so the published mask is a streamed u8 volume (Volume::streamed) that the
// bricked renderer reads brick by brick like any streamed channel, and a RangedVoxelSource, so
// render bricks without selected voxels are culled without a read or an upload.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "core/ranged_source.hpp"
#include "core/result.hpp"
#include "core/volume.hpp"
#include "segment/mask_stats.hpp"

namespace fluocast::segment {

inline constexpr int kSparseBrick = 32;

class SparseMask final : public core::RangedVoxelSource {
 public:
  struct Brick {
    std::vector<std::uint8_t> voxels;  // kSparseBrick³, x fastest; voxels outside the volume are 0
    MaskSums sums;                     // of this brick, dataset coordinates
  };

  SparseMask(glm::ivec3 dims, glm::dvec3 spacing_um);

  glm::ivec3 dims() const { return dims_; }
  glm::dvec3 spacing_um() const { return spacing_um_; }
  glm::ivec3 grid() const { return grid_; }
  std::size_t allocated_bricks() const { return bricks_.size(); }
  // Host bytes one brick costs (voxels and bookkeeping).
  static constexpr std::size_t brick_bytes() {
    return static_cast<std::size_t>(kSparseBrick) * kSparseBrick * kSparseBrick + sizeof(Brick) + 16;
  }
  // Host bytes this version holds (as if it shared nothing).
  std::size_t bytes() const;

  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override;
  std::optional<std::array<double, 2>> known_range(glm::ivec3 origin, glm::ivec3 size) const override;

  // A new mask: this one with the sparse bricks covering [lo, lo + size) (lo and size on the
  // kSparseBrick grid, or reaching the volume's end) taken from `box`, a dense u8 volume placed at
  // `box_lo` that contains that region; `channel_box` (same placement and dims, may be null) gives
  // the intensities of the bricks' sums. With `clear_outside` every other brick is dropped.
  // Bricks that come out all zero are not kept.
  core::Result<std::shared_ptr<const SparseMask>> with_region(const core::Volume& box, const core::Volume* channel_box,
                                                              glm::ivec3 box_lo, glm::ivec3 lo, glm::ivec3 size,
                                                              bool clear_outside) const;
  // The empty mask of the same grid.
  std::shared_ptr<const SparseMask> cleared() const;
  // The same bricks (shared) under another voxel size (a stored mask restored on its channel).
  std::shared_ptr<const SparseMask> with_spacing(glm::dvec3 spacing_um) const;

  MaskStats stats() const;
  // Voxels whose value differs from `other` (same dims): only bricks that are not shared are compared.
  std::size_t count_changed(const SparseMask& other) const;
  // The allocated bricks in index order (index = (z * grid.y + y) * grid.x + x of the brick).
  template <typename F> void for_each_brick(F&& f) const {
    for (const auto& entry : bricks_) f(entry.first, *entry.second);
  }
  // The origin (dataset voxels) of the brick with that index.
  glm::ivec3 brick_origin(std::uint32_t index) const { return origin_of(index); }
  std::uint32_t brick_count() const { return static_cast<std::uint32_t>(grid_.x) * grid_.y * grid_.z; }
  // A mask made of given bricks (a stored mask read back): indices strictly increasing and inside
  // the grid, each brick kSparseBrick³ voxels with zeros outside the volume; anything else is
  // kInvalidArgument and nothing is built.
  static core::Result<std::shared_ptr<const SparseMask>> from_bricks(
      glm::ivec3 dims, glm::dvec3 spacing_um, std::vector<std::pair<std::uint32_t, std::shared_ptr<const Brick>>> bricks);
  // Brick pointers (for counting bricks shared between versions).
  template <typename F> void for_each_pointer(F&& f) const {
    for (const auto& entry : bricks_) f(static_cast<const void*>(entry.second.get()));
  }

 private:
  using Entry = std::pair<std::uint32_t, std::shared_ptr<const Brick>>;
  std::uint32_t index_of(glm::ivec3 brick) const {
    return static_cast<std::uint32_t>((brick.z * grid_.y + brick.y) * grid_.x + brick.x);
  }
  glm::ivec3 origin_of(std::uint32_t index) const;
  const Brick* find(std::uint32_t index) const;

  glm::ivec3 dims_{0};
  glm::dvec3 spacing_um_{1.0};
  glm::ivec3 grid_{0};
  std::vector<Entry> bricks_;  // sorted by index: memory follows the selection, not the volume
};

// Bytes of one index entry of a version.
inline constexpr std::size_t kSparseEntryBytes = sizeof(std::uint32_t) + sizeof(std::shared_ptr<int>);

// Undo/redo of a sparse mask: earlier versions themselves (they share their untouched bricks
// with the current one, so a step costs the bricks the stroke changed). Bounded by steps and by
// the distinct bytes of all versions together with the current one; oldest steps go first.
class SparseMaskHistory {
 public:
  explicit SparseMaskHistory(std::size_t max_steps = 32) : max_steps_(max_steps) {}
  void record(std::shared_ptr<const SparseMask> before);
  // The version to restore; `current` goes on the other stack. Nothing there → kNotFound.
  core::Result<std::shared_ptr<const SparseMask>> undo(std::shared_ptr<const SparseMask> current);
  core::Result<std::shared_ptr<const SparseMask>> redo(std::shared_ptr<const SparseMask> current);
  // Drops the oldest steps until the steps and the bytes (with `current`) fit.
  void trim(const SparseMask& current, std::size_t max_bytes);
  std::size_t bytes(const SparseMask& current) const;
  std::size_t undo_steps() const { return undo_.size(); }
  std::size_t redo_steps() const { return redo_.size(); }

 private:
  std::size_t max_steps_;
  std::vector<std::shared_ptr<const SparseMask>> undo_;  // oldest first
  std::vector<std::shared_ptr<const SparseMask>> redo_;
};

// A dense u8 mask of `channel`'s dims as a sparse one; the bricks' intensities are read from
// `channel` one brick at a time (read_box), so a streamed channel is never read whole.
core::Result<std::shared_ptr<const SparseMask>> sparse_from_dense(const core::Volume& mask, const core::Volume& channel);
// The dense u8 volume of a sparse mask (the channel became an in-memory one).
core::Volume dense_of(const SparseMask& mask);

// A streamed u8 volume over `mask` (what frames and the session see).
std::shared_ptr<const core::Volume> sparse_mask_volume(std::shared_ptr<const SparseMask> mask);
// The SparseMask behind a volume made by sparse_mask_volume, or null.
const SparseMask* sparse_mask_of(const core::Volume& volume);

// Host bytes of the distinct bricks over several versions (bricks they share count once) and of
// every version's index.
std::size_t distinct_bytes(const std::vector<const SparseMask*>& versions);

}  // namespace fluocast::segment
