#include "render/label_bricks.hpp"

namespace fluocast::render {

std::vector<std::uint8_t> label_brick_occupancy(const HostLabelIds& ids, const BrickLayout& layout) {
  std::vector<std::uint8_t> occupied(layout.bricks.size(), 0);
  if (ids.dims() != layout.dims) return occupied;
  for (std::size_t b = 0; b < layout.bricks.size(); ++b) {
    const Brick& brick = layout.bricks[b];
    occupied[b] = ids.any_label(brick.tex_lo, brick.tex_hi) ? 1 : 0;
  }
  return occupied;
}

}  // namespace fluocast::render
