#include "io/lsm_metadata.hpp"

#include <cstring>

namespace fluocast::io {

namespace {
template <typename T>
T read_le(std::span<const std::byte> b, std::size_t offset) {
  T v{};
  std::memcpy(&v, b.data() + offset, sizeof v);  // LSM files are little-endian, as is every host we build for
  return v;
}
}  // namespace

core::Result<LsmInfo> parse_lsm_info(std::span<const std::byte> tag) {
  constexpr std::size_t kNeeded = 124;  // up to OffsetChannelDataTypes
  if (tag.size() < kNeeded) {
    return core::make_error(core::ErrorCode::kCorruptData, "CZ_LSMINFO is truncated (" + std::to_string(tag.size()) + " bytes)");
  }
  const auto magic = read_le<std::uint32_t>(tag, 0);
  if (magic != 0x00300494C && magic != 0x00400494C) {
    return core::make_error(core::ErrorCode::kCorruptData, "CZ_LSMINFO has an unknown magic number");
  }
  LsmInfo info;
  info.dim_x = read_le<std::int32_t>(tag, 8);
  info.dim_y = read_le<std::int32_t>(tag, 12);
  info.dim_z = read_le<std::int32_t>(tag, 16);
  info.channels = read_le<std::int32_t>(tag, 20);
  info.dim_time = read_le<std::int32_t>(tag, 24);
  info.data_type = read_le<std::int32_t>(tag, 28);
  info.voxel_x_m = read_le<double>(tag, 40);
  info.voxel_y_m = read_le<double>(tag, 48);
  info.voxel_z_m = read_le<double>(tag, 56);
  info.channel_colors_offset = read_le<std::uint32_t>(tag, 108);
  info.time_interval_s = read_le<double>(tag, 112);
  if (info.dim_x <= 0 || info.dim_y <= 0 || info.dim_z <= 0 || info.channels <= 0 || info.dim_time <= 0) {
    return core::make_error(core::ErrorCode::kCorruptData,
                            "CZ_LSMINFO declares a non-positive dimension (" + std::to_string(info.dim_x) + "x" +
                                std::to_string(info.dim_y) + "x" + std::to_string(info.dim_z) + ", " +
                                std::to_string(info.channels) + " channels, " + std::to_string(info.dim_time) +
                                " timepoints)");
  }
  return info;
}

LsmChannelBlock parse_lsm_channel_block(std::span<const std::byte> block) {
  LsmChannelBlock out;
  if (block.size() < 24) return out;
  const auto size = std::min<std::size_t>(read_le<std::uint32_t>(block, 0), block.size());
  const auto colors = read_le<std::uint32_t>(block, 4);
  const auto names = read_le<std::uint32_t>(block, 8);
  const auto colors_offset = read_le<std::uint32_t>(block, 12);
  const auto names_offset = read_le<std::uint32_t>(block, 16);
  if (colors < 1024 && colors_offset <= size && colors * 4ull <= size - colors_offset) {
    for (std::uint32_t i = 0; i < colors; ++i) {
      const std::size_t at = colors_offset + i * 4ull;
      const auto r = static_cast<unsigned char>(block[at]);
      const auto g = static_cast<unsigned char>(block[at + 1]);
      const auto b = static_cast<unsigned char>(block[at + 2]);
      out.colors.emplace_back(r / 255.0f, g / 255.0f, b / 255.0f);
    }
  }
  // Names: each a 4-byte length (including the NUL) then the text, as written by ZEN/AIM.
  std::size_t at = names_offset;
  while (out.names.size() < names && names < 1024 && at + 4 <= size) {
    const auto length = read_le<std::uint32_t>(block, at);
    at += 4;
    if (length == 0 || length > size - at) break;
    std::string name(reinterpret_cast<const char*>(block.data() + at), length);
    if (const auto nul = name.find('\0'); nul != std::string::npos) name.resize(nul);
    out.names.push_back(std::move(name));
    at += length;
  }
  return out;
}

}  // namespace fluocast::io
