#pragma once
// A stroke rasterized into the viewport: each pixel is outside, in the outer region (r2) or in the
// inner region (r1) of the swept brush disks. The GPU samples it per voxel after projecting the
// voxel centre, so a pixel disk becomes a cylinder or cone in the volume.
#include <cstdint>
#include <vector>

#include "core/result.hpp"
#include "segment/brush.hpp"

namespace fluocast::segment {

enum class Coverage : std::uint8_t { kNone = 0, kOuter = 1, kInner = 2 };

class StrokeRaster {
 public:
  int width() const { return width_; }
  int height() const { return height_; }
  // Row 0 at the top.
  Coverage at(int x, int y) const { return static_cast<Coverage>(cells_[static_cast<std::size_t>(y) * width_ + x]); }
  const std::vector<std::uint8_t>& cells() const { return cells_; }
  // Conservative: true when any pixel of [x0,x1]×[y0,y1] (inclusive, clamped to the view) may be
  // covered; answered on square tiles (1 px up to ~1 M pixels, coarser beyond so the table stays
  // ≤ ~4 MB), so it can say true for a rectangle that only touches a covered tile, never false
  // for one holding a covered pixel.
  bool any_covered(int x0, int y0, int x1, int y1) const;
  int tile_px() const { return tile_px_; }
  // Bounding box of covered pixels; empty() when nothing is covered.
  bool empty() const { return covered_pixels_ == 0; }
  std::size_t covered_pixels() const { return covered_pixels_; }
  double max_outer_radius_px() const { return max_outer_radius_px_; }

  friend core::Result<StrokeRaster> rasterize_stroke(const StrokeRequest& request);

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<std::uint8_t> cells_;
  int tile_px_ = 1;
  int tiles_x_ = 0;
  int tiles_y_ = 0;
  std::vector<std::uint32_t> summed_;  // summed-area table of covered tiles, (tiles_x+1)×(tiles_y+1)
  std::size_t covered_pixels_ = 0;
  double max_outer_radius_px_ = 0.0;
};

// Pixel (i,j) is covered by a stamp sequence when its centre (i+0.5, j+0.5) lies within the
// tapered capsule between consecutive stamps (radius interpolated linearly along the segment).
// Validates the request first.
core::Result<StrokeRaster> rasterize_stroke(const StrokeRequest& request);

}  // namespace fluocast::segment
