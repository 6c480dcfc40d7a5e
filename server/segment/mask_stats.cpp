#include "segment/mask_stats.hpp"

#include <algorithm>

#include <glm/common.hpp>

#include "segment/sparse_mask.hpp"

namespace fluocast::segment {

namespace {
core::Status check_mask(const core::Volume& mask) {
  if (mask.type() != core::DataType::kU8 || mask.voxel_count() == 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask must be a non-empty u8 volume");
  }
  return {};
}
}  // namespace

MaskSums sum_mask_region(const core::Volume& mask, const core::Volume* channel, glm::ivec3 lo, glm::ivec3 size) {
  MaskSums sums;
  const glm::ivec3 d = mask.dims();
  lo = glm::clamp(lo, glm::ivec3(0), d);
  const glm::ivec3 hi = glm::clamp(lo + size, glm::ivec3(0), d);
  const auto values = mask.as<const std::uint8_t>();
  const double scale = channel != nullptr ? channel->intensity_scale() : 1.0;
  for (int z = lo.z; z < hi.z; ++z) {
    for (int y = lo.y; y < hi.y; ++y) {
      std::size_t i = mask.index(lo.x, y, z);
      for (int x = lo.x; x < hi.x; ++x, ++i) {
        const std::uint8_t v = values[i];
        if (v == 0) continue;
        ++sums.nonzero;
        sums.value_sum += v;
        if (v < kSelectedLevel) continue;
        ++sums.selected;
        sums.lo = glm::min(sums.lo, glm::ivec3(x, y, z));
        sums.hi = glm::max(sums.hi, glm::ivec3(x, y, z));
        if (channel != nullptr) sums.intensity_sum += channel->normalized(x, y, z) * scale;
      }
    }
  }
  return sums;
}

MaskStats stats_from_sums(const MaskSums& sums, glm::dvec3 s) {
  MaskStats stats;
  stats.selected_voxels = sums.selected;
  stats.mask_sum = static_cast<double>(sums.value_sum) / 255.0;
  stats.selected_volume_um3 = static_cast<double>(sums.selected) * s.x * s.y * s.z;
  if (sums.selected > 0) {
    stats.bbox_lo = sums.lo;
    stats.bbox_hi = sums.hi;
    stats.mean_intensity = sums.intensity_sum / static_cast<double>(sums.selected);
  }
  return stats;
}

core::Result<MaskStats> compute_mask_stats(const core::Volume& mask, const core::Volume* channel) {
  if (auto s = check_mask(mask); !s) return s.error();
  // A streamed channel's sparse mask keeps its sums per brick (intensities included).
  if (const SparseMask* sparse = sparse_mask_of(mask)) return sparse->stats();
  if (mask.is_streamed()) return core::make_error(core::ErrorCode::kUnsupported, "the mask is not in memory");
  if (channel != nullptr && channel->dims() != mask.dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask and channel dimensions differ");
  }
  return stats_from_sums(sum_mask_region(mask, channel, glm::ivec3(0), mask.dims()), mask.spacing_um());
}

core::Result<std::size_t> count_changed_voxels(const core::Volume& before, const core::Volume& after) {
  if (auto s = check_mask(before); !s) return s.error();
  if (auto s = check_mask(after); !s) return s.error();
  if (before.dims() != after.dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask dimensions differ");
  }
  const SparseMask* sparse_a = sparse_mask_of(before);
  const SparseMask* sparse_b = sparse_mask_of(after);
  if (sparse_a != nullptr && sparse_b != nullptr) return sparse_a->count_changed(*sparse_b);
  if (before.is_streamed() || after.is_streamed()) {
    return core::make_error(core::ErrorCode::kUnsupported, "the mask is not in memory");
  }
  const auto a = before.as<const std::uint8_t>();
  const auto b = after.as<const std::uint8_t>();
  std::size_t changed = 0;
  for (std::size_t i = 0; i < a.size(); ++i) changed += a[i] != b[i] ? 1 : 0;
  return changed;
}

core::Result<core::Volume> binarize_mask(const core::Volume& mask) {
  if (auto s = check_mask(mask); !s) return s.error();
  if (mask.is_streamed()) {
    return core::make_error(core::ErrorCode::kUnsupported,
                            "exporting the selection of a channel streamed from disk as one TIFF needs the whole mask "
                            "in memory; raise --cache-mb above the timepoint's size to load it whole");
  }
  core::Volume out(mask.dims(), core::DataType::kU8, mask.spacing_um());
  const auto in = mask.as<const std::uint8_t>();
  auto o = out.as<std::uint8_t>();
  for (std::size_t i = 0; i < in.size(); ++i) o[i] = in[i] >= kSelectedLevel ? 255 : 0;
  out.compute_range();
  return out;
}

}  // namespace fluocast::segment
