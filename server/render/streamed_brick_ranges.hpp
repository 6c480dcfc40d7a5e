#pragma once
// Brick value ranges of a streamed channel (core::Volume::streamed) before any brick is read:
// from the coarse range grid its reader kept at open (core::ValueRangeGrid), so the first frame
// already skips bricks that are empty under the current thresholds (issue #9 p1).
#include <vector>

#include "core/volume.hpp"
#include "render/brick_layout.hpp"

namespace fluocast::render {

// Per brick, brick_value_ranges' units: the range of the grid cells its texture box touches
// (conservative: cells reach past the box), NaN/-Inf as 0 and +Inf as the channel's max like the
// upload; kUnknownBrickRange (never culled) for every brick when the source has no grid.
std::vector<float> streamed_brick_value_ranges(const core::Volume& volume, const BrickLayout& layout);

}  // namespace fluocast::render
