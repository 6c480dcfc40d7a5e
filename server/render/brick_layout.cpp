#include "render/brick_layout.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include "core/ranged_source.hpp"
#include "core/value_range_grid.hpp"
#include "render/streamed_brick_ranges.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {

BrickLayout make_brick_layout(glm::ivec3 dims, int core_size) {
  BrickLayout layout;
  layout.dims = dims;
  layout.core_size = std::max(core_size, 1);
  layout.grid = (dims + (layout.core_size - 1)) / layout.core_size;
  layout.bricks.reserve(static_cast<std::size_t>(layout.grid.x) * layout.grid.y * layout.grid.z);
  for (int z = 0; z < layout.grid.z; ++z)
    for (int y = 0; y < layout.grid.y; ++y)
      for (int x = 0; x < layout.grid.x; ++x) {
        Brick b;
        b.index = {x, y, z};
        b.core_lo = b.index * layout.core_size;
        b.core_hi = glm::min(b.core_lo + layout.core_size, dims);
        b.tex_lo = glm::max(b.core_lo - kBrickApron, glm::ivec3(0));
        b.tex_hi = glm::min(b.core_hi + kBrickApron, dims);
        layout.bricks.push_back(b);
      }
  return layout;
}

int choose_brick_core(glm::ivec3 dims, std::size_t bytes_per_voxel, int max_texture_size, std::size_t budget_bytes,
                      int forced) {
  if (forced > 0) return forced;
  const int largest_side = std::max({dims.x, dims.y, dims.z});
  int core = 16;
  while (true) {
    const int next = core * 2;
    if (next + 2 * kBrickApron > max_texture_size) break;
    const double brick_bytes = std::pow(static_cast<double>(next + 2 * kBrickApron), 3.0) * static_cast<double>(bytes_per_voxel);
    if (budget_bytes != 0 && brick_bytes > static_cast<double>(budget_bytes) / 4.0) break;
    if (core >= largest_side) break;
    core = next;
  }
  return core;
}

bool needs_bricking(glm::ivec3 dims, std::size_t bytes_per_voxel, int channels, int max_texture_size,
                    std::size_t budget_bytes) {
  if (dims.x > max_texture_size || dims.y > max_texture_size || dims.z > max_texture_size) return true;
  if (budget_bytes == 0) return false;
  const double bytes = static_cast<double>(dims.x) * dims.y * dims.z * static_cast<double>(bytes_per_voxel) * channels;
  return bytes > static_cast<double>(budget_bytes);
}

void sort_front_to_back(const BrickLayout& layout, bool perspective, glm::vec3 eye_voxel, glm::vec3 forward_voxel,
                        std::vector<int>& order) {
  const float core = static_cast<float>(layout.core_size);
  const auto key = [&](int i) {
    const Brick& b = layout.bricks[static_cast<std::size_t>(i)];
    const glm::vec3 centre = (glm::vec3(b.core_lo) + glm::vec3(b.core_hi)) * 0.5f;
    if (!perspective) return glm::dot(centre, forward_voxel);
    // Grid distance of the brick from the eye's (continuous) grid position along each axis.
    const glm::vec3 eye_cell = eye_voxel / core;
    const glm::vec3 lo = glm::vec3(b.index), hi = lo + 1.0f;
    const glm::vec3 d = glm::max(glm::max(lo - eye_cell, eye_cell - hi), glm::vec3(0.0f));
    return d.x + d.y + d.z;
  };
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const float ka = key(a), kb = key(b);
    return ka != kb ? ka < kb : a < b;
  });
}

std::array<float, 2> box_value_range(std::span<const std::byte> bytes, core::DataType type) {
  float lo = std::numeric_limits<float>::infinity(), hi = -std::numeric_limits<float>::infinity();
  const auto scan = [&](const auto* values, std::size_t n, float unit) {
    for (std::size_t i = 0; i < n; ++i) {
      const float v = static_cast<float>(values[i]);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    lo *= unit;
    hi *= unit;
  };
  switch (type) {
    case core::DataType::kU8: scan(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), 1.0f / 255.0f); break;
    case core::DataType::kU16: scan(reinterpret_cast<const std::uint16_t*>(bytes.data()), bytes.size() / 2, 1.0f / 65535.0f); break;
    case core::DataType::kF32: scan(reinterpret_cast<const float*>(bytes.data()), bytes.size() / 4, 1.0f); break;
  }
  return {lo, hi};
}

std::vector<float> brick_value_ranges(const core::Volume& volume, const BrickLayout& layout) {
  // A surveyed source (the reader's open pass kept a range grid): every brick from the grid.
  if (core::surveyed_source(volume) != nullptr) return streamed_brick_value_ranges(volume, layout);
  if (volume.is_streamed()) {
    std::vector<float> unknown(layout.bricks.size() * 2);
    // A source that knows its ranges (a sparse selection mask) gives them without reading.
    const auto* ranged = dynamic_cast<const core::RangedVoxelSource*>(volume.source().get());
    const float unit = volume.type() == core::DataType::kU8    ? 1.0f / 255.0f
                       : volume.type() == core::DataType::kU16 ? 1.0f / 65535.0f
                                                                : 1.0f;
    for (std::size_t i = 0; i < layout.bricks.size(); ++i) {
      const Brick& b = layout.bricks[i];
      const auto known = ranged != nullptr ? ranged->known_range(b.tex_lo, b.tex_size()) : std::nullopt;
      unknown[i * 2] = known ? static_cast<float>((*known)[0]) * unit : kUnknownBrickRange[0];
      unknown[i * 2 + 1] = known ? static_cast<float>((*known)[1]) * unit : kUnknownBrickRange[1];
    }
    return unknown;
  }
  std::vector<float> out(layout.bricks.size() * 2);
  const float max_finite = static_cast<float>(std::max(volume.max_value(), 0.0));
  const auto scan = [&](auto values, float unit) {
    for (std::size_t i = 0; i < layout.bricks.size(); ++i) {
      const Brick& b = layout.bricks[i];
      float lo = std::numeric_limits<float>::infinity(), hi = -std::numeric_limits<float>::infinity();
      for (int z = b.tex_lo.z; z < b.tex_hi.z; ++z)
        for (int y = b.tex_lo.y; y < b.tex_hi.y; ++y) {
          const std::size_t row = volume.index(0, y, z);
          for (int x = b.tex_lo.x; x < b.tex_hi.x; ++x) {
            float v = static_cast<float>(values[row + static_cast<std::size_t>(x)]);
            if constexpr (std::is_same_v<typename decltype(values)::value_type, float>) v = finite_voxel(v, max_finite);
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
        }
      out[i * 2] = lo * unit;
      out[i * 2 + 1] = hi * unit;
    }
  };
  switch (volume.type()) {
    case core::DataType::kU8: scan(volume.as<const std::uint8_t>(), 1.0f / 255.0f); break;
    case core::DataType::kU16: scan(volume.as<const std::uint16_t>(), 1.0f / 65535.0f); break;
    case core::DataType::kF32: scan(volume.as<const float>(), 1.0f); break;
  }
  return out;
}

}  // namespace fluocast::render
