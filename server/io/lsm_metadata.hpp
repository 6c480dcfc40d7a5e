#pragma once
// Zeiss LSM: the CZ_LSMINFO private tag (34412) and the channel colors/names block it points to.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"

namespace fluocast::io {

inline constexpr std::uint32_t kLsmInfoTag = 34412;

struct LsmInfo {
  std::int32_t dim_x = 0, dim_y = 0, dim_z = 0, channels = 0, dim_time = 0;
  std::int32_t data_type = 0;  // 1 = 8-bit, 2 = 12-bit, 5 = float, 0 = per channel
  double voxel_x_m = 0.0, voxel_y_m = 0.0, voxel_z_m = 0.0;
  double time_interval_s = 0.0;
  std::uint32_t channel_colors_offset = 0;  // file offset of the colors/names block, 0 = none
};

// Parses the tag's bytes (little-endian, as LSM always is); checks the magic number and that
// the sizes are positive.
core::Result<LsmInfo> parse_lsm_info(std::span<const std::byte> tag);

struct LsmChannelBlock {
  std::vector<std::string> names;
  std::vector<glm::vec3> colors;
};

// Parses the colors/names block (bytes from its start to at most the end of the file).
// Malformed blocks yield what could be read: names and colors are optional metadata.
LsmChannelBlock parse_lsm_channel_block(std::span<const std::byte> block);

}  // namespace fluocast::io
