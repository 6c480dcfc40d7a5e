#include "segment/channel_calc.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <optional>
#include <span>

#include "core/ranged_source.hpp"
#include "core/streamed_volume.hpp"
#include "io/raw_nrrd_writer.hpp"
#include "segment/mask_stats.hpp"

namespace fluocast::segment {

const char* channel_op_name(ChannelOp op) {
  switch (op) {
    case ChannelOp::kAdd: return "add";
    case ChannelOp::kSubtract: return "subtract";
    case ChannelOp::kDivide: return "divide";
    case ChannelOp::kMin: return "min";
    case ChannelOp::kInvert: return "invert";
  }
  return "add";
}

namespace {

// Normalized intensity x = r · scale in [0,1] (floats: NaN → 0, clamped) of voxel i of a buffer of
// the channel's voxels (the whole channel, or a slab of it: the scale is always the channel's).
class NormalizedReader {
 public:
  NormalizedReader(const core::Volume& channel, std::span<const std::byte> voxels)
      : type_(channel.type()), data_(voxels.data()) {
    switch (type_) {
      case core::DataType::kU8: factor_ = channel.intensity_scale() / 255.0; break;
      case core::DataType::kU16: factor_ = channel.intensity_scale() / 65535.0; break;
      case core::DataType::kF32: factor_ = channel.intensity_scale(); break;
    }
  }
  double operator()(std::size_t i) const {
    double raw = 0.0;
    switch (type_) {
      case core::DataType::kU8: raw = reinterpret_cast<const std::uint8_t*>(data_)[i]; break;
      case core::DataType::kU16: raw = reinterpret_cast<const std::uint16_t*>(data_)[i]; break;
      case core::DataType::kF32: raw = reinterpret_cast<const float*>(data_)[i]; break;
    }
    const double x = raw * factor_;
    return std::isnan(x) ? 0.0 : std::clamp(x, 0.0, 1.0);
  }

 private:
  core::DataType type_;
  const std::byte* data_;
  double factor_ = 1.0;
};

void store(core::DataType type, std::byte* out, std::size_t i, double x) {
  switch (type) {
    case core::DataType::kU8:
      reinterpret_cast<std::uint8_t*>(out)[i] = static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0, 1.0) * 255.0));
      break;
    case core::DataType::kU16:
      reinterpret_cast<std::uint16_t*>(out)[i] =
          static_cast<std::uint16_t>(std::lround(std::clamp(x, 0.0, 1.0) * 65535.0));
      break;
    case core::DataType::kF32: reinterpret_cast<float*>(out)[i] = static_cast<float>(x); break;
  }
}

core::DataType result_type(ChannelOp op, const core::Volume& a) {
  return op == ChannelOp::kDivide ? core::DataType::kF32 : a.type();
}

// The voxel arithmetic of every calculation, in memory or slab by slab: n voxels into `out`.
void calculate_voxels(ChannelOp op, const NormalizedReader& ra, const NormalizedReader* rb, core::DataType type,
                      std::byte* out, std::size_t n) {
  if (op == ChannelOp::kInvert) {
    for (std::size_t i = 0; i < n; ++i) store(type, out, i, 1.0 - ra(i));
    return;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double x = ra(i);
    const double y = (*rb)(i);
    double r = 0.0;
    switch (op) {
      case ChannelOp::kAdd: r = std::min(x + y, 1.0); break;
      case ChannelOp::kSubtract: r = std::max(x - y, 0.0); break;
      case ChannelOp::kDivide: r = y > 0.0 ? x / y : 0.0; break;
      case ChannelOp::kMin: r = std::min(x, y); break;
      case ChannelOp::kInvert: break;
    }
    store(type, out, i, r);
  }
}

// Zeroes, in place, the voxels whose selection differs from `keep_selected`.
void mask_voxels(std::byte* voxels, std::size_t bpv, const std::uint8_t* mask, std::size_t n, bool keep_selected) {
  for (std::size_t i = 0; i < n; ++i) {
    const bool selected = mask[i] >= kSelectedLevel;
    if (selected != keep_selected) std::fill_n(voxels + i * bpv, bpv, std::byte{0});
  }
}

core::Status check_pair_shape(const core::Volume& a, const core::Volume* b, bool need_b) {
  if (a.voxel_count() == 0) return core::make_error(core::ErrorCode::kInvalidArgument, "channel A is empty");
  if (!need_b) return {};
  if (b == nullptr) return core::make_error(core::ErrorCode::kInvalidArgument, "channel B is missing");
  if (a.dims() != b->dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "channels A and B have different dimensions");
  }
  return {};
}

core::Status check_pair(const core::Volume& a, const core::Volume* b, bool need_b) {
  if (auto s = core::require_in_memory(a, "a channel calculation"); !s) return s;
  if (b != nullptr) {
    if (auto s = core::require_in_memory(*b, "a channel calculation"); !s) return s;
  }
  return check_pair_shape(a, b, need_b);
}

core::Status check_mask_shape(const core::Volume& channel, const core::Volume& mask) {
  if (channel.voxel_count() == 0) return core::make_error(core::ErrorCode::kInvalidArgument, "channel is empty");
  if (mask.type() != core::DataType::kU8 || mask.dims() != channel.dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask must be u8 with the channel's dimensions");
  }
  return {};
}

core::Status check_mask(const core::Volume& channel, const core::Volume& mask) {
  if (auto s = core::require_in_memory(channel, "extracting or deleting a selection"); !s) return s;
  if (auto s = core::require_in_memory(mask, "extracting or deleting a selection"); !s) return s;
  return check_mask_shape(channel, mask);
}

core::Result<core::Volume> masked_copy(const core::Volume& channel, const core::Volume& mask, bool keep_selected) {
  if (auto s = check_mask(channel, mask); !s) return s.error();
  core::Volume out = channel;
  mask_voxels(out.bytes().data(), core::bytes_per_voxel(channel.type()), mask.as<const std::uint8_t>().data(),
              mask.voxel_count(), keep_selected);
  out.set_significant_bits(channel.significant_bits());
  out.compute_range();
  return out;
}

// ---- slab by slab ----

// A buffer of `planes` whole planes of a channel, filled by read_box, never zeroed first.
struct SlabBuffer {
  SlabBuffer(glm::ivec3 dims, core::DataType type, int planes)
      : plane_bytes(static_cast<std::size_t>(dims.x) * static_cast<std::size_t>(dims.y) * core::bytes_per_voxel(type)),
        bytes(std::make_unique_for_overwrite<std::byte[]>(plane_bytes * static_cast<std::size_t>(planes))),
        size(plane_bytes * static_cast<std::size_t>(planes)) {}
  std::span<std::byte> planes(int count) const { return {bytes.get(), plane_bytes * static_cast<std::size_t>(count)}; }
  std::size_t plane_bytes;
  std::unique_ptr<std::byte[]> bytes;
  std::size_t size;
};

int slab_planes(glm::ivec3 dims, std::size_t largest_bpv, std::size_t slab_bytes) {
  const std::size_t plane = static_cast<std::size_t>(dims.x) * static_cast<std::size_t>(dims.y) * largest_bpv;
  return static_cast<int>(std::clamp<std::size_t>(slab_bytes / plane, 1, static_cast<std::size_t>(dims.z)));
}

core::Status read_planes(const core::Volume& channel, int z0, int count, std::span<std::byte> out) {
  const glm::ivec3 dims = channel.dims();
  return channel.read_box({0, 0, z0}, {dims.x, dims.y, count}, out);
}

// The mask's known range over planes [z0, z0 + count) without reading them (a sparse mask knows
// where it holds nothing), or nullopt.
std::optional<std::array<double, 2>> known_mask_range(const core::Volume& mask, int z0, int count) {
  const auto* ranged = dynamic_cast<const core::RangedVoxelSource*>(mask.source().get());
  if (ranged == nullptr) return std::nullopt;
  const glm::ivec3 dims = mask.dims();
  return ranged->known_range({0, 0, z0}, {dims.x, dims.y, count});
}

// Writes the result (shape and spacing of `shape`, voxels of `type`) slab by slab: `fill(z0,
// count, out)` computes planes [z0, z0 + count) into `out`. `held` counts the caller's slab
// buffers, for the peak.
template <typename Fill>
core::Result<StreamedCalcStats> write_slabs(const std::filesystem::path& target, const core::Volume& shape,
                                            core::DataType type, int planes, std::size_t held,
                                            const StreamedCalcOptions& options, Fill&& fill) {
  const glm::ivec3 dims = shape.dims();
  auto writer = io::RawNrrdWriter::create(target, dims, type, shape.spacing_um(), "the new channel",
                                          options.disk_reserve_bytes);
  if (!writer) return writer.error();
  SlabBuffer out(dims, type, planes);
  StreamedCalcStats stats;
  stats.type = type;
  stats.file_voxel_bytes = writer->voxel_bytes();
  stats.peak_buffer_bytes = held + out.size;
  for (int z0 = 0; z0 < dims.z; z0 += planes) {
    const int count = std::min(planes, dims.z - z0);
    const std::span<std::byte> slab = out.planes(count);
    if (auto s = fill(z0, count, slab); !s) return s.error();
    if (auto s = writer->write(slab); !s) return s.error();
    ++stats.slabs;
    if (options.report) {
      if (auto s = options.report(static_cast<double>(z0 + count) / dims.z); !s) return s.error();
    }
  }
  if (auto s = writer->commit(); !s) return s.error();
  return stats;
}

core::Result<StreamedCalcStats> write_masked(const std::filesystem::path& target, const core::Volume& channel,
                                             const core::Volume& mask, bool keep_selected,
                                             const StreamedCalcOptions& options) {
  if (auto s = check_mask_shape(channel, mask); !s) return s.error();
  const glm::ivec3 dims = channel.dims();
  const std::size_t bpv = core::bytes_per_voxel(channel.type());
  const int planes = slab_planes(dims, bpv, options.slab_bytes);
  // The result slab is the channel's slab, masked in place: one buffer for both.
  SlabBuffer mask_slab(dims, core::DataType::kU8, planes);
  const std::size_t plane_voxels = static_cast<std::size_t>(dims.x) * static_cast<std::size_t>(dims.y);
  return write_slabs(target, channel, channel.type(), planes, mask_slab.size, options,
                     [&](int z0, int count, std::span<std::byte> out) -> core::Status {
                       const auto range = known_mask_range(mask, z0, count);
                       const bool none_selected = range && (*range)[1] < kSelectedLevel;
                       const bool all_selected = range && (*range)[0] >= kSelectedLevel;
                       if ((none_selected && keep_selected) || (all_selected && !keep_selected)) {
                         std::fill(out.begin(), out.end(), std::byte{0});  // nothing of the channel is kept
                         return {};
                       }
                       if (auto s = read_planes(channel, z0, count, out); !s) return s;
                       if (none_selected || all_selected) return {};  // all of it is kept
                       const std::span<std::byte> m = mask_slab.planes(count);
                       if (auto s = read_planes(mask, z0, count, m); !s) return s;
                       mask_voxels(out.data(), bpv, reinterpret_cast<const std::uint8_t*>(m.data()),
                                   plane_voxels * static_cast<std::size_t>(count), keep_selected);
                       return {};
                     });
}

}  // namespace

core::Result<core::Volume> calculate(ChannelOp op, const core::Volume& a, const core::Volume* b) {
  if (auto s = check_pair(a, b, op != ChannelOp::kInvert); !s) return s.error();
  core::Volume out(a.dims(), result_type(op, a), a.spacing_um());
  const NormalizedReader ra(a, a.bytes());
  if (op == ChannelOp::kInvert) {
    calculate_voxels(op, ra, nullptr, out.type(), out.bytes().data(), a.voxel_count());
  } else {
    const NormalizedReader rb(*b, b->bytes());
    calculate_voxels(op, ra, &rb, out.type(), out.bytes().data(), a.voxel_count());
  }
  out.compute_range();
  return out;
}

core::Result<core::Volume> extract_selection(const core::Volume& channel, const core::Volume& mask) {
  return masked_copy(channel, mask, true);
}

core::Result<core::Volume> delete_selection(const core::Volume& channel, const core::Volume& mask) {
  return masked_copy(channel, mask, false);
}

core::Result<StreamedCalcStats> write_calculation(const std::filesystem::path& target, ChannelOp op,
                                                  const core::Volume& a, const core::Volume* b,
                                                  const StreamedCalcOptions& options) {
  const bool unary = op == ChannelOp::kInvert;
  if (auto s = check_pair_shape(a, b, !unary); !s) return s.error();
  const core::DataType type = result_type(op, a);
  const glm::ivec3 dims = a.dims();
  std::size_t largest_bpv = std::max(core::bytes_per_voxel(a.type()), core::bytes_per_voxel(type));
  if (!unary) largest_bpv = std::max(largest_bpv, core::bytes_per_voxel(b->type()));
  const int planes = slab_planes(dims, largest_bpv, options.slab_bytes);
  SlabBuffer slab_a(dims, a.type(), planes);
  std::optional<SlabBuffer> slab_b;
  if (!unary) slab_b.emplace(dims, b->type(), planes);
  const std::size_t plane_voxels = static_cast<std::size_t>(dims.x) * static_cast<std::size_t>(dims.y);
  return write_slabs(target, a, type, planes, slab_a.size + (slab_b ? slab_b->size : 0), options,
                     [&](int z0, int count, std::span<std::byte> out) -> core::Status {
                       const std::span<std::byte> in_a = slab_a.planes(count);
                       if (auto s = read_planes(a, z0, count, in_a); !s) return s;
                       const NormalizedReader ra(a, in_a);
                       const std::size_t n = plane_voxels * static_cast<std::size_t>(count);
                       if (unary) {
                         calculate_voxels(op, ra, nullptr, type, out.data(), n);
                         return {};
                       }
                       const std::span<std::byte> in_b = slab_b->planes(count);
                       if (auto s = read_planes(*b, z0, count, in_b); !s) return s;
                       const NormalizedReader rb(*b, in_b);
                       calculate_voxels(op, ra, &rb, type, out.data(), n);
                       return {};
                     });
}

core::Result<StreamedCalcStats> write_extract_selection(const std::filesystem::path& target, const core::Volume& channel,
                                                        const core::Volume& mask, const StreamedCalcOptions& options) {
  return write_masked(target, channel, mask, true, options);
}

core::Result<StreamedCalcStats> write_delete_selection(const std::filesystem::path& target, const core::Volume& channel,
                                                       const core::Volume& mask, const StreamedCalcOptions& options) {
  return write_masked(target, channel, mask, false, options);
}

}  // namespace fluocast::segment
