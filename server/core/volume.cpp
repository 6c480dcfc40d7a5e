#include "core/volume.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

namespace fluocast::core {

std::size_t bytes_per_voxel(DataType type) {
  switch (type) {
    case DataType::kU8: return 1;
    case DataType::kU16: return 2;
    case DataType::kF32: return 4;
  }
  return 1;
}

const char* data_type_name(DataType type) {
  switch (type) {
    case DataType::kU8: return "u8";
    case DataType::kU16: return "u16";
    case DataType::kF32: return "f32";
  }
  return "u8";
}

Volume::Volume(glm::ivec3 dims, DataType type, glm::dvec3 spacing_um)
    : dims_(dims), type_(type), spacing_um_(spacing_um) {
  bytes_.resize(voxel_count() * bytes_per_voxel(type));
}

Volume::Volume(glm::ivec3 dims, DataType type, glm::dvec3 spacing_um, std::vector<std::byte> storage)
    : dims_(dims), type_(type), spacing_um_(spacing_um), bytes_(std::move(storage)) {
  bytes_.resize(voxel_count() * bytes_per_voxel(type));
}

Volume Volume::streamed(glm::ivec3 dims, DataType type, glm::dvec3 spacing_um, std::shared_ptr<const VoxelSource> source) {
  Volume volume;
  volume.dims_ = dims;
  volume.type_ = type;
  volume.spacing_um_ = spacing_um;
  volume.source_ = std::move(source);
  return volume;
}

Status Volume::read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const {
  if (origin.x < 0 || origin.y < 0 || origin.z < 0 || size.x <= 0 || size.y <= 0 || size.z <= 0 ||
      origin.x + size.x > dims_.x || origin.y + size.y > dims_.y || origin.z + size.z > dims_.z) {
    return make_error(ErrorCode::kInvalidArgument, "box outside the volume");
  }
  const std::size_t bpv = bytes_per_voxel(type_);
  const std::size_t row = static_cast<std::size_t>(size.x) * bpv;
  if (out.size() != row * static_cast<std::size_t>(size.y) * static_cast<std::size_t>(size.z)) {
    return make_error(ErrorCode::kInvalidArgument, "box buffer size mismatch");
  }
  if (source_) return source_->read_box(origin, size, out);
  std::byte* dst = out.data();
  for (int z = 0; z < size.z; ++z) {
    for (int y = 0; y < size.y; ++y) {
      const std::byte* src = bytes_.data() + index(origin.x, origin.y + y, origin.z + z) * bpv;
      std::copy(src, src + row, dst);
      dst += row;
    }
  }
  return {};
}

void Volume::set_range(double min_value, double max_value) {
  min_value_ = min_value;
  max_value_ = max_value;
  if (significant_bits_ == 0 && type_ != DataType::kF32) {
    const auto max_int = static_cast<std::uint32_t>(std::clamp(max_value, 1.0, 4294967295.0));
    significant_bits_ = std::max(1, static_cast<int>(std::bit_width(max_int)));
  }
}

std::vector<std::byte> Volume::release_bytes() {
  dims_ = glm::ivec3(0);
  std::vector<std::byte> out;
  out.swap(bytes_);
  return out;
}

std::size_t Volume::voxel_count() const {
  return static_cast<std::size_t>(std::max(dims_.x, 0)) * static_cast<std::size_t>(std::max(dims_.y, 0)) *
         static_cast<std::size_t>(std::max(dims_.z, 0));
}

void Volume::compute_range() {
  if (source_) return;
  double lo = 0.0;
  double hi = 0.0;
  auto scan = [&](auto values) {
    bool first = true;
    for (auto v : values) {
      const double d = static_cast<double>(v);
      if (!std::isfinite(d)) continue;
      if (first) { lo = hi = d; first = false; continue; }
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
  };
  switch (type_) {
    case DataType::kU8: scan(as<const std::uint8_t>()); break;
    case DataType::kU16: scan(as<const std::uint16_t>()); break;
    case DataType::kF32: scan(as<const float>()); break;
  }
  min_value_ = lo;
  max_value_ = hi;
  if (significant_bits_ == 0 && type_ != DataType::kF32) {
    const auto max_int = static_cast<std::uint32_t>(std::max(hi, 1.0));
    significant_bits_ = std::max(1, static_cast<int>(std::bit_width(max_int)));
  }
}

double Volume::intensity_scale() const {
  switch (type_) {
    case DataType::kU8: return 1.0;
    case DataType::kU16: return max_value_ > 0.0 ? 65535.0 / max_value_ : 1.0;
    case DataType::kF32: return max_value_ > 0.0 ? 1.0 / max_value_ : 1.0;
  }
  return 1.0;
}

double Volume::raw(int x, int y, int z) const {
  if (source_) {
    std::byte voxel[4] = {};
    const std::size_t bpv = bytes_per_voxel(type_);
    if (!source_->read_box({x, y, z}, {1, 1, 1}, std::span<std::byte>(voxel, bpv))) return std::numeric_limits<double>::quiet_NaN();
    switch (type_) {
      case DataType::kU8: return static_cast<double>(std::to_integer<std::uint8_t>(voxel[0]));
      case DataType::kU16: { std::uint16_t v; std::memcpy(&v, voxel, 2); return v; }
      case DataType::kF32: { float v; std::memcpy(&v, voxel, 4); return v; }
    }
    return 0.0;
  }
  const std::size_t i = index(x, y, z);
  switch (type_) {
    case DataType::kU8: return as<const std::uint8_t>()[i];
    case DataType::kU16: return as<const std::uint16_t>()[i];
    case DataType::kF32: return as<const float>()[i];
  }
  return 0.0;
}

double Volume::normalized(int x, int y, int z) const {
  switch (type_) {
    case DataType::kU8: return raw(x, y, z) / 255.0;
    case DataType::kU16: return raw(x, y, z) / 65535.0;
    case DataType::kF32: return raw(x, y, z);
  }
  return 0.0;
}

Result<std::size_t> checked_volume_bytes(glm::i64vec3 dims, std::int64_t channels, DataType type,
                                         std::size_t max_bytes) {
  if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0 || channels <= 0) {
    return make_error(ErrorCode::kCorruptData, "volume dimensions must be positive (got " + std::to_string(dims.x) +
                                                   "x" + std::to_string(dims.y) + "x" + std::to_string(dims.z) +
                                                   ", " + std::to_string(channels) + " channels)");
  }
  const std::uint64_t limit = max_bytes;
  std::uint64_t total = bytes_per_voxel(type);
  for (std::int64_t factor : {dims.x, dims.y, dims.z, channels}) {
    const auto f = static_cast<std::uint64_t>(factor);
    if (total > limit / f) {
      return make_error(ErrorCode::kResourceExhausted,
                        "volume of " + std::to_string(dims.x) + "x" + std::to_string(dims.y) + "x" +
                            std::to_string(dims.z) + "x" + std::to_string(channels) + " " + data_type_name(type) +
                            " exceeds the limit of " + std::to_string(max_bytes / (1024 * 1024)) + " MiB");
    }
    total *= f;
  }
  return static_cast<std::size_t>(total);
}

}  // namespace fluocast::core
