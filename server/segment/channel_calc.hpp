#pragma once
// Channel calculations (SPEC §6, thesis §4.3) on host volumes: results become new channels of the
// session. Operands are read as normalized intensities x = r · scale (SPEC §1), so a 12-bit and an
// 8-bit channel combine on the same [0,1] axis.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>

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

// ---- Streamed channels (issue #9) ----
// The same calculations when an operand is streamed from disk: the result is computed slab of
// whole planes by slab (the same voxel arithmetic as above, so every voxel equals the in-memory
// result) and written as a one-channel raw NRRD at `target` (io::RawNrrdWriter: atomically, after
// a disk-space check). At most one slab of each operand and of the result is held at a time.
struct StreamedCalcOptions {
  std::size_t slab_bytes = std::size_t{8} << 20;  // per buffer (at least one plane)
  // Called after each slab with the fraction done; an error (kCancelled) stops the job, and no
  // file is left.
  std::function<core::Status(double fraction)> report;
  std::uint64_t disk_reserve_bytes = std::uint64_t{64} << 20;  // left free on the disk
};
struct StreamedCalcStats {
  core::DataType type = core::DataType::kU8;  // the result's
  std::uint64_t file_voxel_bytes = 0;
  int slabs = 0;
  std::size_t peak_buffer_bytes = 0;  // the operand and result slabs held together
};
core::Result<StreamedCalcStats> write_calculation(const std::filesystem::path& target, ChannelOp op,
                                                  const core::Volume& a, const core::Volume* b,
                                                  const StreamedCalcOptions& options = {});
core::Result<StreamedCalcStats> write_extract_selection(const std::filesystem::path& target, const core::Volume& channel,
                                                        const core::Volume& mask, const StreamedCalcOptions& options = {});
core::Result<StreamedCalcStats> write_delete_selection(const std::filesystem::path& target, const core::Volume& channel,
                                                       const core::Volume& mask, const StreamedCalcOptions& options = {});

}  // namespace fluocast::segment
