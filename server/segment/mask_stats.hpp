#pragma once
// Statistics of a selection mask (u8, kSelectedLevel and above = selected): plain data for the
// session's Progress/SelectionState messages.
#include <cstddef>
#include <cstdint>
#include <limits>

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

// Additive sums over a box of a mask, from which MaskStats follow; strokes update them per region
// instead of rescanning the whole volume.
struct MaskSums {
  std::size_t selected = 0;
  std::size_t nonzero = 0;
  std::uint64_t value_sum = 0;
  double intensity_sum = 0.0;  // Σ normalized intensity of selected voxels (0 without a channel)
  glm::ivec3 lo{std::numeric_limits<int>::max()};
  glm::ivec3 hi{-1};
};
// The box is clamped to the volume; `channel` may be null (dims must match the mask's).
MaskSums sum_mask_region(const core::Volume& mask, const core::Volume* channel, glm::ivec3 lo, glm::ivec3 size);
MaskStats stats_from_sums(const MaskSums& sums, glm::dvec3 spacing_um);

// `channel` may be null; when given its dims must match.
core::Result<MaskStats> compute_mask_stats(const core::Volume& mask, const core::Volume* channel = nullptr);
// Voxels whose u8 value differs (dims must match).
core::Result<std::size_t> count_changed_voxels(const core::Volume& before, const core::Volume& after);
// 255 where selected, 0 elsewhere: the batch command's TIFF mask.
core::Result<core::Volume> binarize_mask(const core::Volume& mask);

}  // namespace fluocast::segment
