#include "render/label_bricks.hpp"

#include <algorithm>

namespace fluocast::render {

std::vector<std::uint8_t> label_brick_occupancy(std::span<const std::uint32_t> ids, const BrickLayout& layout) {
  std::vector<std::uint8_t> occupied(layout.bricks.size(), 0);
  const auto dx = static_cast<std::size_t>(layout.dims.x);
  const auto dy = static_cast<std::size_t>(layout.dims.y);
  if (ids.size() != dx * dy * static_cast<std::size_t>(layout.dims.z)) return occupied;
  for (std::size_t b = 0; b < layout.bricks.size(); ++b) {
    const Brick& brick = layout.bricks[b];
    bool any = false;
    for (int z = brick.tex_lo.z; z < brick.tex_hi.z && !any; ++z)
      for (int y = brick.tex_lo.y; y < brick.tex_hi.y && !any; ++y) {
        const auto row = ids.begin() + static_cast<std::ptrdiff_t>((static_cast<std::size_t>(z) * dy + static_cast<std::size_t>(y)) * dx);
        any = std::any_of(row + brick.tex_lo.x, row + brick.tex_hi.x, [](std::uint32_t id) { return id != 0; });
      }
    occupied[b] = any ? 1 : 0;
  }
  return occupied;
}

}  // namespace fluocast::render
