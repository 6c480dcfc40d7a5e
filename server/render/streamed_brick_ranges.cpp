#include "render/streamed_brick_ranges.hpp"

#include <algorithm>

#include "core/value_range_grid.hpp"

namespace fluocast::render {

std::vector<float> streamed_brick_value_ranges(const core::Volume& volume, const BrickLayout& layout) {
  std::vector<float> out(layout.bricks.size() * 2);
  const core::SurveyedSource* survey = core::surveyed_source(volume);
  const core::ValueRangeGrid* grid = survey != nullptr ? survey->ranges() : nullptr;
  if (grid == nullptr || grid->dims() != volume.dims() || grid->type() != volume.type()) {
    for (std::size_t i = 0; i < layout.bricks.size(); ++i) {
      out[i * 2] = kUnknownBrickRange[0];
      out[i * 2 + 1] = kUnknownBrickRange[1];
    }
    return out;
  }
  float unit = 1.0f;
  if (volume.type() == core::DataType::kU8) unit = 1.0f / 255.0f;
  if (volume.type() == core::DataType::kU16) unit = 1.0f / 65535.0f;
  const float max_finite = static_cast<float>(std::max(volume.max_value(), 0.0));
  for (std::size_t i = 0; i < layout.bricks.size(); ++i) {
    const Brick& b = layout.bricks[i];
    core::ValueRangeGrid::Span span = grid->range_over(b.tex_lo, b.tex_hi);
    // Non-finite floats reach the GPU mapped (finite_voxel): they count as those values.
    if (span.nan_or_negative_infinity) {
      span.lo = std::min(span.lo, 0.0f);
      span.hi = std::max(span.hi, 0.0f);
    }
    if (span.positive_infinity) {
      span.lo = std::min(span.lo, max_finite);
      span.hi = std::max(span.hi, max_finite);
    }
    out[i * 2] = span.lo * unit;
    out[i * 2 + 1] = span.hi * unit;
  }
  return out;
}

}  // namespace fluocast::render
