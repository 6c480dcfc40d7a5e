#pragma once
// Statistics of a selection mask (u8, kSelectedLevel and above = selected): plain data for the
// session's Progress/SelectionState messages.
#include <cstddef>
#include <cstdint>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::segment {

// Value at or above which a mask voxel counts as selected (u >= 0.5).
inline constexpr std::uint8_t kSelectedLevel = 128;

struct MaskStats {
  std::size_t selected_voxels = 0;
  double selected_volume_um3 = 0.0;
  double mask_sum = 0.0;            // Σ u over all voxels (u = value / 255)
  glm::ivec3 bbox_lo{0};            // inclusive voxel bounds of the selection; invalid when empty
  glm::ivec3 bbox_hi{-1};
  // Mean normalized intensity (value · intensity scale, SPEC §1) of the selected voxels, when a
  // channel was given; 0 otherwise.
  double mean_intensity = 0.0;
  bool empty() const { return selected_voxels == 0; }
};

// `channel` may be null; when given its dims must match.
core::Result<MaskStats> compute_mask_stats(const core::Volume& mask, const core::Volume* channel = nullptr);
// Voxels whose u8 value differs (dims must match).
core::Result<std::size_t> count_changed_voxels(const core::Volume& before, const core::Volume& after);
// 255 where selected, 0 elsewhere: the batch command's TIFF mask.
core::Result<core::Volume> binarize_mask(const core::Volume& mask);

}  // namespace fluocast::segment
