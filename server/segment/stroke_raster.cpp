#include "segment/stroke_raster.hpp"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace fluocast::segment {

namespace {

struct Stamp {
  glm::dvec2 center;  // pixels, y down
  double inner;
  double outer;
};

// Distance from p to segment ab, and the parameter of the closest point.
void closest_on_segment(glm::dvec2 p, glm::dvec2 a, glm::dvec2 b, double& distance, double& t) {
  const glm::dvec2 ab = b - a;
  const double len2 = glm::dot(ab, ab);
  t = len2 > 0.0 ? std::clamp(glm::dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
  distance = glm::length(p - (a + t * ab));
}

void paint_segment(const Stamp& a, const Stamp& b, int width, int height, std::vector<std::uint8_t>& cells) {
  const double reach = std::max(a.outer, b.outer) + 1.0;
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min(a.center.x, b.center.x) - reach)));
  const int x1 = std::min(width - 1, static_cast<int>(std::ceil(std::max(a.center.x, b.center.x) + reach)));
  const int y0 = std::max(0, static_cast<int>(std::floor(std::min(a.center.y, b.center.y) - reach)));
  const int y1 = std::min(height - 1, static_cast<int>(std::ceil(std::max(a.center.y, b.center.y) + reach)));
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      double d = 0.0;
      double t = 0.0;
      closest_on_segment({x + 0.5, y + 0.5}, a.center, b.center, d, t);
      const double inner = a.inner + t * (b.inner - a.inner);
      const double outer = a.outer + t * (b.outer - a.outer);
      std::uint8_t& cell = cells[static_cast<std::size_t>(y) * width + x];
      if (d <= inner) cell = static_cast<std::uint8_t>(Coverage::kInner);
      else if (d <= outer && cell == 0) cell = static_cast<std::uint8_t>(Coverage::kOuter);
    }
  }
}

}  // namespace

core::Result<StrokeRaster> rasterize_stroke(const StrokeRequest& request) {
  if (auto s = validate(request); !s) return s.error();
  const int w = request.viewport.width;
  const int h = request.viewport.height;
  StrokeRaster raster;
  raster.width_ = w;
  raster.height_ = h;
  raster.cells_.assign(static_cast<std::size_t>(w) * h, 0);

  std::vector<Stamp> stamps;
  stamps.reserve(request.points.size());
  for (const auto& p : request.points) {
    Stamp s;
    s.center = {p.position.x * w, p.position.y * h};
    s.inner = stamp_radius_px(request.brush, request.brush.inner_radius_px, p.pressure);
    s.outer = stamp_radius_px(request.brush, request.brush.outer_radius_px, p.pressure);
    raster.max_outer_radius_px_ = std::max(raster.max_outer_radius_px_, s.outer);
    stamps.push_back(s);
  }
  if (stamps.size() == 1) {
    paint_segment(stamps[0], stamps[0], w, h, raster.cells_);
  } else {
    for (std::size_t i = 0; i + 1 < stamps.size(); ++i) paint_segment(stamps[i], stamps[i + 1], w, h, raster.cells_);
  }

  // Occupancy per tile (a tile is covered when any of its pixels is); a summed-area table over
  // tiles answers rectangle queries in O(1) with bounded memory even for an 8192² view.
  const double pixels = static_cast<double>(w) * h;
  const int t = std::max(1, static_cast<int>(std::ceil(std::sqrt(pixels / (1 << 20)))));
  raster.tile_px_ = t;
  raster.tiles_x_ = (w + t - 1) / t;
  raster.tiles_y_ = (h + t - 1) / t;
  const int tx = raster.tiles_x_;
  const int ty = raster.tiles_y_;
  std::vector<std::uint8_t> tiles(static_cast<std::size_t>(tx) * ty, 0);
  std::size_t covered = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (raster.cells_[static_cast<std::size_t>(y) * w + x] == 0) continue;
      ++covered;
      tiles[static_cast<std::size_t>(y / t) * tx + x / t] = 1;
    }
  }
  raster.covered_pixels_ = covered;
  raster.summed_.assign(static_cast<std::size_t>(tx + 1) * (ty + 1), 0);
  for (int y = 0; y < ty; ++y) {
    std::uint32_t row = 0;
    for (int x = 0; x < tx; ++x) {
      row += tiles[static_cast<std::size_t>(y) * tx + x];
      raster.summed_[static_cast<std::size_t>(y + 1) * (tx + 1) + x + 1] =
          raster.summed_[static_cast<std::size_t>(y) * (tx + 1) + x + 1] + row;
    }
  }
  return raster;
}

bool StrokeRaster::any_covered(int x0, int y0, int x1, int y1) const {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, width_ - 1);
  y1 = std::min(y1, height_ - 1);
  if (x0 > x1 || y0 > y1 || covered_pixels_ == 0) return false;
  const int t0x = x0 / tile_px_;
  const int t0y = y0 / tile_px_;
  const int t1x = x1 / tile_px_;
  const int t1y = y1 / tile_px_;
  const auto at = [&](int x, int y) { return summed_[static_cast<std::size_t>(y) * (tiles_x_ + 1) + x]; };
  return at(t1x + 1, t1y + 1) - at(t0x, t1y + 1) - at(t1x + 1, t0y) + at(t0x, t0y) > 0;
}

}  // namespace fluocast::segment
