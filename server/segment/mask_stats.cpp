#include "segment/mask_stats.hpp"

#include <algorithm>

#include <glm/common.hpp>

namespace fluocast::segment {

namespace {
core::Status check_mask(const core::Volume& mask) {
  if (mask.type() != core::DataType::kU8 || mask.voxel_count() == 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask must be a non-empty u8 volume");
  }
  return {};
}
}  // namespace

core::Result<MaskStats> compute_mask_stats(const core::Volume& mask, const core::Volume* channel) {
  if (auto s = check_mask(mask); !s) return s.error();
  if (channel != nullptr && channel->dims() != mask.dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask and channel dimensions differ");
  }
  MaskStats stats;
  const auto values = mask.as<const std::uint8_t>();
  const glm::ivec3 d = mask.dims();
  const double scale = channel != nullptr ? channel->intensity_scale() : 1.0;
  double intensity_sum = 0.0;
  glm::ivec3 lo{d};
  glm::ivec3 hi{-1};
  std::size_t i = 0;
  std::uint64_t sum = 0;
  for (int z = 0; z < d.z; ++z) {
    for (int y = 0; y < d.y; ++y) {
      for (int x = 0; x < d.x; ++x, ++i) {
        const std::uint8_t v = values[i];
        sum += v;
        if (v < kSelectedLevel) continue;
        ++stats.selected_voxels;
        lo = glm::min(lo, glm::ivec3(x, y, z));
        hi = glm::max(hi, glm::ivec3(x, y, z));
        if (channel != nullptr) intensity_sum += channel->normalized(x, y, z) * scale;
      }
    }
  }
  stats.mask_sum = static_cast<double>(sum) / 255.0;
  const glm::dvec3 s = mask.spacing_um();
  stats.selected_volume_um3 = static_cast<double>(stats.selected_voxels) * s.x * s.y * s.z;
  if (stats.selected_voxels > 0) {
    stats.bbox_lo = lo;
    stats.bbox_hi = hi;
    stats.mean_intensity = intensity_sum / static_cast<double>(stats.selected_voxels);
  }
  return stats;
}

core::Result<std::size_t> count_changed_voxels(const core::Volume& before, const core::Volume& after) {
  if (auto s = check_mask(before); !s) return s.error();
  if (auto s = check_mask(after); !s) return s.error();
  if (before.dims() != after.dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask dimensions differ");
  }
  const auto a = before.as<const std::uint8_t>();
  const auto b = after.as<const std::uint8_t>();
  std::size_t changed = 0;
  for (std::size_t i = 0; i < a.size(); ++i) changed += a[i] != b[i] ? 1 : 0;
  return changed;
}

core::Result<core::Volume> binarize_mask(const core::Volume& mask) {
  if (auto s = check_mask(mask); !s) return s.error();
  core::Volume out(mask.dims(), core::DataType::kU8, mask.spacing_um());
  const auto in = mask.as<const std::uint8_t>();
  auto o = out.as<std::uint8_t>();
  for (std::size_t i = 0; i < in.size(); ++i) o[i] = in[i] >= kSelectedLevel ? 255 : 0;
  out.compute_range();
  return out;
}

}  // namespace fluocast::segment
