#include "render/streamed_brick_ranges.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>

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

// Min and max of the voxels [first, last] (inclusive, volume coordinates) of a texture box
// `values` that starts at `tex_lo` and holds `size` voxels per axis, times `unit`.
template <typename T>
std::array<float, 2> box_range(const T* values, glm::ivec3 tex_lo, glm::ivec3 size, glm::ivec3 first, glm::ivec3 last,
                               float unit) {
  T lo = std::numeric_limits<T>::max(), hi = std::numeric_limits<T>::lowest();
  for (int z = first.z; z <= last.z; ++z)
    for (int y = first.y; y <= last.y; ++y) {
      const T* row = values + (static_cast<std::size_t>(z - tex_lo.z) * static_cast<std::size_t>(size.y) +
                               static_cast<std::size_t>(y - tex_lo.y)) *
                                  static_cast<std::size_t>(size.x);
      for (int x = first.x - tex_lo.x; x <= last.x - tex_lo.x; ++x) {
        lo = std::min(lo, row[x]);
        hi = std::max(hi, row[x]);
      }
    }
  return {static_cast<float>(lo) * unit, static_cast<float>(hi) * unit};
}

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

void exact_cells_from_brick(std::vector<float>& min_max, glm::ivec3 cell_dims, int cell_size, const core::Volume& volume,
                            const Brick& brick, std::span<const std::byte> bytes) {
  if (cell_size <= 0 || bytes.size() != brick.tex_voxels() * core::bytes_per_voxel(volume.type()) ||
      min_max.size() != static_cast<std::size_t>(cell_dims.x) * cell_dims.y * cell_dims.z * 2) {
    return;
  }
  const glm::ivec3 d = volume.dims();
  const int b = cell_size;
  // Cells whose reach [b*c, min(b*(c + 1), d - 1)] lies inside the texture box: those over the
  // core (the apron holds the voxel past it; at the volume's far faces the reach is clamped).
  glm::ivec3 first_cell, last_cell;
  for (int a = 0; a < 3; ++a) {
    first_cell[a] = (brick.tex_lo[a] + b - 1) / b;
    last_cell[a] = std::min(cell_dims[a] - 1, brick.tex_hi[a] >= d[a] ? cell_dims[a] - 1 : (brick.tex_hi[a] - 1) / b - 1);
  }
  const SpanToStored to_stored(volume);
  const glm::ivec3 size = brick.tex_size();
  for (int z = first_cell.z; z <= last_cell.z; ++z)
    for (int y = first_cell.y; y <= last_cell.y; ++y)
      for (int x = first_cell.x; x <= last_cell.x; ++x) {
        const glm::ivec3 first = glm::ivec3(x, y, z) * b;
        const glm::ivec3 last = glm::min(first + b, d - 1);
        std::array<float, 2> r{};
        switch (volume.type()) {
          case core::DataType::kU8:
            r = box_range(reinterpret_cast<const std::uint8_t*>(bytes.data()), brick.tex_lo, size, first, last, to_stored.unit);
            break;
          case core::DataType::kU16:
            r = box_range(reinterpret_cast<const std::uint16_t*>(bytes.data()), brick.tex_lo, size, first, last, to_stored.unit);
            break;
          case core::DataType::kF32:
            r = box_range(reinterpret_cast<const float*>(bytes.data()), brick.tex_lo, size, first, last, to_stored.unit);
            break;
        }
        const std::size_t cell = ((static_cast<std::size_t>(z) * cell_dims.y + y) * cell_dims.x + x) * 2;
        min_max[cell] = r[0];
        min_max[cell + 1] = r[1];
      }
}

}  // namespace fluocast::render
