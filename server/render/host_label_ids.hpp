#pragma once
// Label IDs of a channel kept on the host for the bricked path (issue #9 p5, SPEC §7): either a
// dense array of the channel's dims (a label set of a channel held in memory) or only the 32³
// bricks that hold labels, each as a palette of its IDs plus 16-bit indices into it (the components
// of a selection on a channel streamed from disk: memory follows the selection, 2 B per voxel of
// its bricks). The bricked renderer asks which of its render bricks hold a label and copies a
// render brick's box out for upload. Plain data, no GL; immutable once built (shared by frames).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"

namespace fluocast::render {

class HostLabelIds {
 public:
  static constexpr int kBrickEdge = 32;  // the sparse form's bricks (segment::SparseMask's too)

  // `ids` holds dims.x * dims.y * dims.z IDs, x-fastest (an aliasing pointer into a label volume is fine).
  static core::Result<std::shared_ptr<const HostLabelIds>> dense(std::shared_ptr<const std::vector<std::uint32_t>> ids,
                                                                 glm::ivec3 dims);

  glm::ivec3 dims() const { return dims_; }
  bool sparse() const { return !dense_; }
  // The dense IDs (x-fastest, dims), or null for the sparse form.
  const std::uint32_t* dense_ids() const { return dense_ ? dense_->data() : nullptr; }
  // Whether a voxel of [lo, hi) (hi exclusive, clamped to dims) holds a label (ID != 0).
  bool any_label(glm::ivec3 lo, glm::ivec3 hi) const;
  // The IDs of the box at `lo` of `size` voxels into `out` (x-fastest, size.x*size.y*size.z);
  // voxels outside the volume or outside every stored brick are 0.
  void read_box(glm::ivec3 lo, glm::ivec3 size, std::span<std::uint32_t> out) const;
  std::uint32_t at(glm::ivec3 voxel) const;
  std::size_t brick_count() const { return bricks_.size(); }  // sparse form: bricks stored
  std::size_t host_bytes() const;                             // what this holds (the dense array too)

 private:
  friend class SparseLabelIdsBuilder;
  struct Brick {
    std::vector<std::uint32_t> palette;  // palette[0] = 0
    std::vector<std::uint16_t> index;    // kBrickEdge³, x-fastest, into palette
  };
  HostLabelIds() = default;
  const Brick* brick_at(glm::ivec3 brick) const;  // null: no labels there
  // Sparse form: visit(brick, origin, l, h) for each stored brick that the voxel box [lo, hi)
  // (non-empty, inside dims) overlaps, with [l, h) the part of the box in it, in volume voxels;
  // stops at the first visit that returns true, and returns whether one did.
  template <typename Visit>
  bool visit_stored_bricks(glm::ivec3 lo, glm::ivec3 hi, Visit&& visit) const;

  glm::ivec3 dims_{0};
  std::shared_ptr<const std::vector<std::uint32_t>> dense_;
  glm::ivec3 grid_{0};                // bricks per axis (sparse form)
  std::vector<std::int32_t> slot_;    // per grid brick: index into bricks_, -1 = none
  std::vector<Brick> bricks_;
  std::size_t bytes_ = 0;
};

// Builds the sparse form brick by brick (label::sparse_mask_components' visitor hands each
// painted brick's final IDs in order). Bricks without a label are not stored. Beyond `max_bytes`
// the builder keeps nothing more and finish() reports kResourceExhausted.
class SparseLabelIdsBuilder {
 public:
  SparseLabelIdsBuilder(glm::ivec3 dims, std::size_t max_bytes);
  // `origin`: the brick's first voxel (a multiple of kBrickEdge); `ids`: kBrickEdge³ IDs x-fastest
  // (voxels past the volume's end must be 0). A brick added twice, off the grid or of another size
  // is an error (kept for finish()).
  void add_brick(glm::ivec3 origin, std::span<const std::uint32_t> ids);
  std::size_t bytes() const { return ids_ ? ids_->bytes_ : 0; }
  core::Result<std::shared_ptr<const HostLabelIds>> finish();

 private:
  std::size_t max_bytes_;
  std::unique_ptr<HostLabelIds> ids_;
  core::Status status_;
};

}  // namespace fluocast::render
