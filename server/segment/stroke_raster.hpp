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
  // True when any pixel of [x0,x1]×[y0,y1] (inclusive, clamped to the view) is covered.
  bool any_covered(int x0, int y0, int x1, int y1) const;
  // Bounding box of covered pixels; empty() when nothing is covered.
  bool empty() const { return covered_pixels_ == 0; }
  std::size_t covered_pixels() const { return covered_pixels_; }
  double max_outer_radius_px() const { return max_outer_radius_px_; }

  friend core::Result<StrokeRaster> rasterize_stroke(const StrokeRequest& request);

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<std::uint8_t> cells_;
  std::vector<std::uint32_t> summed_;  // (w+1)×(h+1) summed-area table of covered pixels
  std::size_t covered_pixels_ = 0;
  double max_outer_radius_px_ = 0.0;
};

// Pixel (i,j) is covered by a stamp sequence when its centre (i+0.5, j+0.5) lies within the
// tapered capsule between consecutive stamps (radius interpolated linearly along the segment).
// Validates the request first.
core::Result<StrokeRaster> rasterize_stroke(const StrokeRequest& request);

}  // namespace fluocast::segment
