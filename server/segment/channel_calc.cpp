#include "segment/channel_calc.hpp"

#include "core/streamed_volume.hpp"
#include <algorithm>
#include <cmath>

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

// Normalized intensity x = r · scale in [0,1] (floats: NaN → 0, clamped), voxel i.
class NormalizedReader {
 public:
  explicit NormalizedReader(const core::Volume& v) : v_(v) {
    switch (v.type()) {
      case core::DataType::kU8: factor_ = v.intensity_scale() / 255.0; break;
      case core::DataType::kU16: factor_ = v.intensity_scale() / 65535.0; break;
      case core::DataType::kF32: factor_ = v.intensity_scale(); break;
    }
  }
  double operator()(std::size_t i) const {
    double raw = 0.0;
    switch (v_.type()) {
      case core::DataType::kU8: raw = v_.as<const std::uint8_t>()[i]; break;
      case core::DataType::kU16: raw = v_.as<const std::uint16_t>()[i]; break;
      case core::DataType::kF32: raw = v_.as<const float>()[i]; break;
    }
    const double x = raw * factor_;
    return std::isnan(x) ? 0.0 : std::clamp(x, 0.0, 1.0);
  }

 private:
  const core::Volume& v_;
  double factor_ = 1.0;
};

void store(core::Volume& out, std::size_t i, double x) {
  switch (out.type()) {
    case core::DataType::kU8:
      out.as<std::uint8_t>()[i] = static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0, 1.0) * 255.0));
      break;
    case core::DataType::kU16:
      out.as<std::uint16_t>()[i] = static_cast<std::uint16_t>(std::lround(std::clamp(x, 0.0, 1.0) * 65535.0));
      break;
    case core::DataType::kF32: out.as<float>()[i] = static_cast<float>(x); break;
  }
}

core::Status check_pair(const core::Volume& a, const core::Volume* b, bool need_b) {
  if (auto s = core::require_in_memory(a, "a channel calculation"); !s) return s;
  if (b != nullptr) {
    if (auto s = core::require_in_memory(*b, "a channel calculation"); !s) return s;
  }
  if (a.voxel_count() == 0) return core::make_error(core::ErrorCode::kInvalidArgument, "channel A is empty");
  if (!need_b) return {};
  if (b == nullptr) return core::make_error(core::ErrorCode::kInvalidArgument, "channel B is missing");
  if (a.dims() != b->dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "channels A and B have different dimensions");
  }
  return {};
}

core::Status check_mask(const core::Volume& channel, const core::Volume& mask) {
  if (auto s = core::require_in_memory(channel, "extracting or deleting a selection"); !s) return s;
  if (auto s = core::require_in_memory(mask, "extracting or deleting a selection"); !s) return s;
  if (channel.voxel_count() == 0) return core::make_error(core::ErrorCode::kInvalidArgument, "channel is empty");
  if (mask.type() != core::DataType::kU8 || mask.dims() != channel.dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask must be u8 with the channel's dimensions");
  }
  return {};
}

core::Result<core::Volume> masked_copy(const core::Volume& channel, const core::Volume& mask, bool keep_selected) {
  if (auto s = check_mask(channel, mask); !s) return s.error();
  core::Volume out = channel;
  const auto m = mask.as<const std::uint8_t>();
  const std::size_t bpv = core::bytes_per_voxel(channel.type());
  auto bytes = out.bytes();
  for (std::size_t i = 0; i < m.size(); ++i) {
    const bool selected = m[i] >= kSelectedLevel;
    if (selected != keep_selected) std::fill_n(bytes.begin() + static_cast<std::ptrdiff_t>(i * bpv), bpv, std::byte{0});
  }
  out.set_significant_bits(channel.significant_bits());
  out.compute_range();
  return out;
}

}  // namespace

core::Result<core::Volume> calculate(ChannelOp op, const core::Volume& a, const core::Volume* b) {
  if (auto s = check_pair(a, b, op != ChannelOp::kInvert); !s) return s.error();
  const core::DataType type = op == ChannelOp::kDivide ? core::DataType::kF32 : a.type();
  core::Volume out(a.dims(), type, a.spacing_um());
  const NormalizedReader ra(a);
  const std::size_t n = a.voxel_count();
  if (op == ChannelOp::kInvert) {
    for (std::size_t i = 0; i < n; ++i) store(out, i, 1.0 - ra(i));
  } else {
    const NormalizedReader rb(*b);
    for (std::size_t i = 0; i < n; ++i) {
      const double x = ra(i);
      const double y = rb(i);
      double r = 0.0;
      switch (op) {
        case ChannelOp::kAdd: r = std::min(x + y, 1.0); break;
        case ChannelOp::kSubtract: r = std::max(x - y, 0.0); break;
        case ChannelOp::kDivide: r = y > 0.0 ? x / y : 0.0; break;
        case ChannelOp::kMin: r = std::min(x, y); break;
        case ChannelOp::kInvert: break;
      }
      store(out, i, r);
    }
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

}  // namespace fluocast::segment
