#pragma once
// Channel calculations (SPEC §6, thesis §4.3) on host volumes: results become new channels of the
// session. Operands are read as normalized intensities x = r · scale (SPEC §1), so a 12-bit and an
// 8-bit channel combine on the same [0,1] axis.
#include <cstdint>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::segment {

enum class ChannelOp : std::uint8_t {
  kAdd,       // min(a + b, 1)
  kSubtract,  // max(a − b, 0)
  kDivide,    // a / b as f32, 0 where b = 0 (guard)
  kMin,       // min(a, b): "AND", colocalization
  kInvert,    // 1 − a (b unused)
};

const char* channel_op_name(ChannelOp op);

// Result type: A's type (u8 → u8, u16 → u16 on the full 16-bit range, f32 → f32) except kDivide,
// which is f32 (ratios exceed 1). Spacing from A. Mismatched dims → kInvalidArgument.
// `b` is ignored (may be null) for kInvert.
core::Result<core::Volume> calculate(ChannelOp op, const core::Volume& a, const core::Volume* b);

// The selected part of a channel as a new channel (unselected voxels 0), same type.
core::Result<core::Volume> extract_selection(const core::Volume& channel, const core::Volume& mask);
// The channel with the selected voxels set to 0.
core::Result<core::Volume> delete_selection(const core::Volume& channel, const core::Volume& mask);

}  // namespace fluocast::segment
