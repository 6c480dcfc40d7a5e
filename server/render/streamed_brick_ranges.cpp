#include "render/streamed_brick_ranges.hpp"

#include <algorithm>
#include <cstdint>

#include <glm/common.hpp>
#include <glm/vec3.hpp>

#include "core/value_range_grid.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {

namespace {

// The volume's grid when it describes these voxels, else null.
const core::ValueRangeGrid* grid_of(const core::Volume& volume) {
  const core::SurveyedSource* survey = core::surveyed_source(volume);
  const core::ValueRangeGrid* grid = survey != nullptr ? survey->ranges() : nullptr;
  if (grid == nullptr || grid->dims() != volume.dims() || grid->type() != volume.type()) return nullptr;
  return grid;
}

// A grid span in brick_value_ranges' units, with non-finite floats as they reach the GPU
// (finite_voxel): NaN/-Inf count as 0, +Inf as the channel's max.
struct SpanToStored {
  float unit = 1.0f;
  float max_finite = 0.0f;
  explicit SpanToStored(const core::Volume& volume)
      : max_finite(static_cast<float>(std::max(volume.max_value(), 0.0))) {
    if (volume.type() == core::DataType::kU8) unit = 1.0f / 255.0f;
    if (volume.type() == core::DataType::kU16) unit = 1.0f / 65535.0f;
  }
  void operator()(core::ValueRangeGrid::Span span, float* out) const {
    if (span.nan_or_negative_infinity) {
      span.lo = std::min(span.lo, 0.0f);
      span.hi = std::max(span.hi, 0.0f);
    }
    if (span.positive_infinity) {
      span.lo = std::min(span.lo, max_finite);
      span.hi = std::max(span.hi, max_finite);
    }
    out[0] = span.lo * unit;
    out[1] = span.hi * unit;
  }
};

}  // namespace

std::vector<float> streamed_brick_value_ranges(const core::Volume& volume, const BrickLayout& layout) {
  std::vector<float> out(layout.bricks.size() * 2);
  const core::ValueRangeGrid* grid = grid_of(volume);
  if (grid == nullptr) {
    for (std::size_t i = 0; i < layout.bricks.size(); ++i) {
      out[i * 2] = kUnknownBrickRange[0];
      out[i * 2 + 1] = kUnknownBrickRange[1];
    }
    return out;
  }
  const SpanToStored to_stored(volume);
  for (std::size_t i = 0; i < layout.bricks.size(); ++i) {
    const Brick& b = layout.bricks[i];
    to_stored(grid->range_over(b.tex_lo, b.tex_hi), &out[i * 2]);
  }
  return out;
}

int streamed_cell_size(glm::ivec3 dims) {
  int size = occupancy_brick_size(dims);
  const auto count = [&] {
    const glm::i64vec3 cells = (glm::i64vec3(glm::max(dims, glm::ivec3(1))) + std::int64_t{size - 1}) / std::int64_t{size};
    return static_cast<std::size_t>(cells.x * cells.y * cells.z);
  };
  while (count() > kMaxStreamedCells) size *= 2;
  return size;
}

std::vector<float> streamed_cell_min_max(const core::Volume& volume, int cell_size, glm::ivec3& cell_dims) {
  cell_dims = glm::ivec3(0);
  const core::ValueRangeGrid* grid = grid_of(volume);
  if (grid == nullptr || cell_size <= 0) return {};
  const glm::ivec3 d = volume.dims();
  cell_dims = (d + (cell_size - 1)) / cell_size;
  std::vector<float> out(static_cast<std::size_t>(cell_dims.x) * cell_dims.y * cell_dims.z * 2);
  const SpanToStored to_stored(volume);
  std::size_t i = 0;
  for (int z = 0; z < cell_dims.z; ++z)
    for (int y = 0; y < cell_dims.y; ++y)
      for (int x = 0; x < cell_dims.x; ++x, i += 2) {
        // Filtering inside cell b reads voxels up to cell_size*(b+1), the first of the next cell
        // (range_over clamps the box to the volume).
        const glm::ivec3 lo = glm::ivec3(x, y, z) * cell_size;
        to_stored(grid->range_over(lo, lo + cell_size + 1), &out[i]);
      }
  return out;
}

}  // namespace fluocast::render
