#include "core/value_range_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include <glm/common.hpp>

namespace fluocast::core {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

glm::ivec3 cells_for(glm::ivec3 dims, int edge) { return (glm::max(dims, glm::ivec3(1)) + edge - 1) / edge; }

std::size_t cell_count(glm::ivec3 cells) {
  return static_cast<std::size_t>(cells.x) * static_cast<std::size_t>(cells.y) * static_cast<std::size_t>(cells.z);
}

}  // namespace

ValueRangeGrid::ValueRangeGrid(glm::ivec3 dims, DataType type) : dims_(dims), type_(type) {
  while (cell_count(cells_for(dims_, edge_)) > kMaxCells) edge_ *= 2;
  cells_ = cells_for(dims_, edge_);
  const std::size_t n = cell_count(cells_);
  lo_.assign(n, kInf);
  hi_.assign(n, -kInf);
  if (type_ == DataType::kF32) flags_.assign(n, 0);
}

template <typename T>
void ValueRangeGrid::merge_rows(glm::ivec3 origin, glm::ivec3 size, const T* values) {
  for (int z = 0; z < size.z; ++z) {
    const int cz = (origin.z + z) / edge_;
    for (int y = 0; y < size.y; ++y) {
      const int cy = (origin.y + y) / edge_;
      const T* row = values + (static_cast<std::size_t>(z) * static_cast<std::size_t>(size.y) + static_cast<std::size_t>(y)) *
                                  static_cast<std::size_t>(size.x);
      // The row in runs of one cell each.
      for (int x = 0; x < size.x;) {
        const int cx = (origin.x + x) / edge_;
        const int run_end = std::min(size.x, (cx + 1) * edge_ - origin.x);
        const std::size_t cell = cell_index(cx, cy, cz);
        float lo = lo_[cell], hi = hi_[cell];
        if constexpr (std::is_floating_point_v<T>) {
          std::uint8_t flags = flags_[cell];
          for (int i = x; i < run_end; ++i) {
            const float v = row[i];
            if (std::isfinite(v)) {
              lo = std::min(lo, v);
              hi = std::max(hi, v);
            } else {
              flags |= (std::isinf(v) && v > 0.0f) ? 2 : 1;
            }
          }
          flags_[cell] = flags;
        } else {
          for (int i = x; i < run_end; ++i) {
            const float v = static_cast<float>(row[i]);
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
        }
        lo_[cell] = lo;
        hi_[cell] = hi;
        x = run_end;
      }
    }
  }
}

void ValueRangeGrid::merge_box(glm::ivec3 origin, glm::ivec3 size, std::span<const std::byte> bytes) {
  switch (type_) {
    case DataType::kU8: merge_rows(origin, size, reinterpret_cast<const std::uint8_t*>(bytes.data())); break;
    case DataType::kU16: merge_rows(origin, size, reinterpret_cast<const std::uint16_t*>(bytes.data())); break;
    case DataType::kF32: merge_rows(origin, size, reinterpret_cast<const float*>(bytes.data())); break;
  }
}

ValueRangeGrid::Span ValueRangeGrid::range_over(glm::ivec3 lo, glm::ivec3 hi) const {
  const glm::ivec3 c0 = glm::clamp(lo, glm::ivec3(0), dims_) / edge_;
  const glm::ivec3 c1 = glm::min((glm::clamp(hi, glm::ivec3(0), dims_) + edge_ - 1) / edge_, cells_);
  Span out{kInf, -kInf, false, false};
  for (int cz = c0.z; cz < c1.z; ++cz)
    for (int cy = c0.y; cy < c1.y; ++cy)
      for (int cx = c0.x; cx < c1.x; ++cx) {
        const std::size_t cell = cell_index(cx, cy, cz);
        out.lo = std::min(out.lo, lo_[cell]);
        out.hi = std::max(out.hi, hi_[cell]);
        if (!flags_.empty()) {
          out.nan_or_negative_infinity = out.nan_or_negative_infinity || (flags_[cell] & 1) != 0;
          out.positive_infinity = out.positive_infinity || (flags_[cell] & 2) != 0;
        }
      }
  return out;
}

bool ValueRangeGrid::range(double& lo, double& hi) const {
  float l = kInf, h = -kInf;
  for (std::size_t i = 0; i < lo_.size(); ++i) {
    l = std::min(l, lo_[i]);
    h = std::max(h, hi_[i]);
  }
  if (l > h) return false;
  lo = l;
  hi = h;
  return true;
}

}  // namespace fluocast::core
