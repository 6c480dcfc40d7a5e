#pragma once
// What a reader's open-time pass over a streamed channel learned (issue #9 p1 and p2 for
// core::Volume::streamed): a coarse min/max grid, so the renderer knows which bricks are empty
// under the current thresholds before reading any, and the box edges the source reads cheaply
// (its chunks or planes), so whole-channel passes (the pyramid build) decode each chunk once.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::core {

// Min and max (finite values, storage units) per cubic cell of a channel. Bounded: the cell edge
// starts at 2 voxels and doubles until at most kMaxCells cells cover the channel (2.25 MiB at
// most; a 256x256x64 channel gets 4^3 cells, a 2048x2048x256 one 16^3). Brick texture boxes start
// and end on even voxels (power-of-two cores, an apron of 2), so 2^3 cells give exact brick
// ranges and coarser cells reach at most edge - 2 voxels past a brick.
class ValueRangeGrid {
 public:
  static constexpr std::size_t kMaxCells = std::size_t{1} << 18;
  static constexpr int kMinCellEdge = 2;

  ValueRangeGrid(glm::ivec3 dims, DataType type);

  // Merges the voxels of the box [origin, origin + size) (inside dims; x fastest, `type`) into
  // the cells they fall in. Boxes need not align with cells.
  void merge_box(glm::ivec3 origin, glm::ivec3 size, std::span<const std::byte> bytes);

  // Values of the voxels in every cell that touches the voxel box [lo, hi) (clamped to dims):
  // finite min/max (lo > hi when there is none) and whether NaN or -Inf / +Inf occur (floats).
  struct Span {
    float lo = 0.0f;
    float hi = 0.0f;
    bool nan_or_negative_infinity = false;
    bool positive_infinity = false;
  };
  Span range_over(glm::ivec3 lo, glm::ivec3 hi) const;
  // Finite min/max over the whole channel; false when it holds no finite voxel.
  bool range(double& lo, double& hi) const;

  glm::ivec3 dims() const { return dims_; }
  DataType type() const { return type_; }
  int cell_edge() const { return edge_; }
  glm::ivec3 cells() const { return cells_; }
  std::size_t bytes() const { return lo_.size() * sizeof(float) * 2 + flags_.size(); }

 private:
  std::size_t cell_index(int cx, int cy, int cz) const {
    return (static_cast<std::size_t>(cz) * static_cast<std::size_t>(cells_.y) + static_cast<std::size_t>(cy)) *
               static_cast<std::size_t>(cells_.x) +
           static_cast<std::size_t>(cx);
  }
  template <typename T>
  void merge_rows(glm::ivec3 origin, glm::ivec3 size, const T* values);

  glm::ivec3 dims_{0};
  DataType type_ = DataType::kU8;
  int edge_ = kMinCellEdge;
  glm::ivec3 cells_{0};
  std::vector<float> lo_, hi_;        // +inf / -inf while a cell has no finite voxel
  std::vector<std::uint8_t> flags_;  // floats: bit 0 NaN or -Inf seen, bit 1 +Inf seen
};

// A streamed channel's source together with its open-time survey. Readers wrap their source in
// one after the range pass; read_box goes straight to the wrapped source.
class SurveyedSource final : public VoxelSource {
 public:
  SurveyedSource(std::shared_ptr<const VoxelSource> inner, glm::ivec3 read_granularity,
                 std::shared_ptr<const ValueRangeGrid> ranges)
      : inner_(std::move(inner)), granularity_(read_granularity), ranges_(std::move(ranges)) {}
  Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    return inner_->read_box(origin, size, out);
  }
  // Box edges that decode each chunk (zarr) or plane (TIFF: dims.x, dims.y, 1) once.
  glm::ivec3 read_granularity() const { return granularity_; }
  const ValueRangeGrid* ranges() const { return ranges_.get(); }

 private:
  std::shared_ptr<const VoxelSource> inner_;
  glm::ivec3 granularity_;
  std::shared_ptr<const ValueRangeGrid> ranges_;
};

// The survey of a streamed volume's source, or null (dense volumes, unsurveyed sources).
inline const SurveyedSource* surveyed_source(const Volume& volume) {
  return volume.is_streamed() ? dynamic_cast<const SurveyedSource*>(volume.source().get()) : nullptr;
}

}  // namespace fluocast::core
