#include "label/label_volume.hpp"

#include "core/streamed_volume.hpp"
#include <algorithm>
#include <cmath>
#include <string>

namespace fluocast::label {
namespace {

core::Status check_dims_spacing(glm::ivec3 dims, glm::dvec3 spacing, const char* what) {
  if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            std::string(what) + " is empty (dims " + std::to_string(dims.x) + "x" +
                                std::to_string(dims.y) + "x" + std::to_string(dims.z) + ")");
  }
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(spacing[a]) || spacing[a] <= 0.0) {
      return core::make_error(core::ErrorCode::kInvalidArgument,
                              std::string(what) + " has a non-positive or non-finite voxel size");
    }
  }
  return {};
}

}  // namespace

core::Status validate(const LabelVolume& labels) {
  if (auto s = check_dims_spacing(labels.dims, labels.spacing_um, "label volume"); !s) return s;
  if (labels.ids.size() != labels.voxel_count()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "label volume storage does not match its dims");
  }
  return {};
}

core::Status validate_volume(const core::Volume& volume) {
  if (auto s = check_dims_spacing(volume.dims(), volume.spacing_um(), "volume"); !s) return s;
  if (auto s = core::require_in_memory(volume, "labelling"); !s) return s;
  if (volume.byte_size() != volume.voxel_count() * core::bytes_per_voxel(volume.type())) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "volume storage does not match its dims");
  }
  return {};
}

core::Result<std::vector<float>> normalized_intensity(const core::Volume& volume) {
  if (auto s = validate_volume(volume); !s) return s.error();
  const std::size_t n = volume.voxel_count();
  std::vector<float> out(n);
  // The true maximum, computed here rather than trusted from the caller, so an unranged volume works.
  double max_value = 0.0;
  switch (volume.type()) {
    case core::DataType::kU8:
      max_value = 255.0;
      break;
    case core::DataType::kU16:
      for (auto v : volume.as<std::uint16_t>()) max_value = std::max<double>(max_value, v);
      break;
    case core::DataType::kF32:
      for (auto v : volume.as<float>()) {
        if (std::isfinite(v)) max_value = std::max<double>(max_value, v);
      }
      break;
  }
  const double inv = max_value > 0.0 ? 1.0 / max_value : 0.0;
  switch (volume.type()) {
    case core::DataType::kU8: {
      auto src = volume.as<std::uint8_t>();
      for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>(src[i] * inv);
      break;
    }
    case core::DataType::kU16: {
      auto src = volume.as<std::uint16_t>();
      for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>(src[i] * inv);
      break;
    }
    case core::DataType::kF32: {
      auto src = volume.as<float>();
      for (std::size_t i = 0; i < n; ++i) {
        const float v = src[i];
        out[i] = std::isfinite(v) && v > 0.0f ? static_cast<float>(std::min(1.0, v * inv)) : 0.0f;
      }
      break;
    }
  }
  return out;
}

double intensity_inverse_scale(const core::Volume& volume) {
  if (volume.type() == core::DataType::kU8) return 1.0 / 255.0;
  double max_value = volume.max_value();
  if (!volume.is_streamed()) {
    max_value = 0.0;
    if (volume.type() == core::DataType::kU16) {
      for (auto v : volume.as<const std::uint16_t>()) max_value = std::max<double>(max_value, v);
    } else {
      for (auto v : volume.as<const float>()) {
        if (std::isfinite(v)) max_value = std::max<double>(max_value, v);
      }
    }
  }
  return max_value > 0.0 ? 1.0 / max_value : 0.0;
}

}  // namespace fluocast::label
