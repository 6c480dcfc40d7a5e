#include "render/streamed_brick_ranges.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>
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

namespace {

// The cells whose reach [b*c, min(b*(c + 1), d - 1)] lies inside the texture box [tex_lo,
// tex_hi): those over the core (the apron holds the voxel past it; at the volume's far faces the
// reach is clamped). Empty (a count of 0 on some axis) when there are none.
void cells_inside(glm::ivec3 d, int b, glm::ivec3 tex_lo, glm::ivec3 tex_hi, glm::ivec3& first, glm::ivec3& count) {
  const glm::ivec3 cell_dims = (d + (b - 1)) / b;
  for (int a = 0; a < 3; ++a) {
    first[a] = (tex_lo[a] + b - 1) / b;
    const int last = std::min(cell_dims[a] - 1, tex_hi[a] >= d[a] ? cell_dims[a] - 1 : (tex_hi[a] - 1) / b - 1);
    count[a] = std::max(0, last - first[a] + 1);
  }
}

}  // namespace

std::size_t exact_brick_cells_bytes(glm::ivec3 dims, int cell_size, glm::ivec3 tex_lo, glm::ivec3 tex_size) {
  if (cell_size <= 0) return 0;
  glm::ivec3 first, count;
  cells_inside(dims, cell_size, tex_lo, tex_lo + tex_size, first, count);
  return static_cast<std::size_t>(count.x) * count.y * count.z * 2 * sizeof(float);
}

BrickCells exact_brick_cells(const core::Volume& volume, int cell_size, glm::ivec3 tex_lo, glm::ivec3 size,
                             std::span<const std::byte> bytes) {
  BrickCells out;
  const std::size_t voxels = static_cast<std::size_t>(size.x) * size.y * size.z;
  if (cell_size <= 0 || bytes.size() != voxels * core::bytes_per_voxel(volume.type())) return out;
  const glm::ivec3 d = volume.dims();
  const int b = cell_size;
  out.cell_size = b;
  cells_inside(d, b, tex_lo, tex_lo + size, out.first, out.count);
  out.min_max.resize(static_cast<std::size_t>(out.count.x) * out.count.y * out.count.z * 2);
  const SpanToStored to_stored(volume);
  std::size_t cell = 0;
  for (int z = out.first.z; z < out.first.z + out.count.z; ++z)
    for (int y = out.first.y; y < out.first.y + out.count.y; ++y)
      for (int x = out.first.x; x < out.first.x + out.count.x; ++x, cell += 2) {
        const glm::ivec3 first = glm::ivec3(x, y, z) * b;
        const glm::ivec3 last = glm::min(first + b, d - 1);
        std::array<float, 2> r{};
        switch (volume.type()) {
          case core::DataType::kU8:
            r = box_range(reinterpret_cast<const std::uint8_t*>(bytes.data()), tex_lo, size, first, last, to_stored.unit);
            break;
          case core::DataType::kU16:
            r = box_range(reinterpret_cast<const std::uint16_t*>(bytes.data()), tex_lo, size, first, last, to_stored.unit);
            break;
          case core::DataType::kF32:
            r = box_range(reinterpret_cast<const float*>(bytes.data()), tex_lo, size, first, last, to_stored.unit);
            break;
        }
        out.min_max[cell] = r[0];
        out.min_max[cell + 1] = r[1];
      }
  return out;
}

void apply_brick_cells(std::vector<float>& min_max, glm::ivec3 cell_dims, int cell_size, const BrickCells& cells) {
  const glm::ivec3 end = cells.first + cells.count;
  if (cells.cell_size != cell_size || cells.min_max.empty() || glm::any(glm::greaterThan(end, cell_dims)) ||
      min_max.size() != static_cast<std::size_t>(cell_dims.x) * cell_dims.y * cell_dims.z * 2) {
    return;
  }
  const std::size_t row = static_cast<std::size_t>(cells.count.x) * 2;
  const float* from = cells.min_max.data();
  for (int z = cells.first.z; z < end.z; ++z)
    for (int y = cells.first.y; y < end.y; ++y, from += row) {
      const std::size_t at = ((static_cast<std::size_t>(z) * cell_dims.y + y) * cell_dims.x + cells.first.x) * 2;
      std::copy(from, from + row, min_max.begin() + static_cast<std::ptrdiff_t>(at));
    }
}

void exact_cells_from_brick(std::vector<float>& min_max, glm::ivec3 cell_dims, int cell_size, const core::Volume& volume,
                            const Brick& brick, std::span<const std::byte> bytes) {
  apply_brick_cells(min_max, cell_dims, cell_size, exact_brick_cells(volume, cell_size, brick.tex_lo, brick.tex_size(), bytes));
}

}  // namespace fluocast::render
