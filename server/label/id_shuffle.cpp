#include "label/id_shuffle.hpp"

#include <algorithm>
#include <string>

namespace fluocast::label {

int bits_for_extent(int extent) {
  int bits = 0;
  while (bits < 31 && (std::int64_t{1} << bits) < extent) ++bits;
  return bits;
}

std::uint32_t reverse_bits(std::uint32_t value, int bits) {
  std::uint32_t out = 0;
  for (int i = 0; i < bits; ++i) {
    out = (out << 1) | ((value >> i) & 1u);
  }
  return out;
}

core::Result<ShuffleGrid> ShuffleGrid::create(glm::ivec3 dims) {
  if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "ID shuffling needs positive dimensions");
  }
  const glm::ivec3 bits{bits_for_extent(dims.x), bits_for_extent(dims.y), bits_for_extent(dims.z)};
  if (bits.x + bits.y + bits.z > 30) {  // bit 31 marks large components (brainbow.hpp)
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "volume too large for 32-bit shuffled IDs (padded grid needs " +
                                std::to_string(bits.x + bits.y + bits.z) + " bits, at most 30)");
  }
  return ShuffleGrid(dims, bits);
}

std::uint32_t ShuffleGrid::interleaved(glm::ivec3 voxel) const {
  const std::uint32_t rev[3] = {reverse_bits(static_cast<std::uint32_t>(voxel.x), bits_.x),
                                reverse_bits(static_cast<std::uint32_t>(voxel.y), bits_.y),
                                reverse_bits(static_cast<std::uint32_t>(voxel.z), bits_.z)};
  const int nbits[3] = {bits_.x, bits_.y, bits_.z};
  const int rounds = std::max({bits_.x, bits_.y, bits_.z});
  std::uint32_t out = 0;
  for (int r = 0; r < rounds; ++r) {
    for (int a = 0; a < 3; ++a) {
      if (r < nbits[a]) out = (out << 1) | ((rev[a] >> (nbits[a] - 1 - r)) & 1u);
    }
  }
  return out;
}

glm::ivec3 ShuffleGrid::origin_of(std::uint32_t id) const {
  const std::uint32_t code = id_count() - id;
  const int nbits[3] = {bits_.x, bits_.y, bits_.z};
  const int rounds = std::max({bits_.x, bits_.y, bits_.z});
  std::uint32_t rev[3] = {0, 0, 0};
  int consumed = 0;
  const int total = total_bits();
  for (int r = 0; r < rounds; ++r) {
    for (int a = 0; a < 3; ++a) {
      if (r < nbits[a]) {
        const std::uint32_t bit = (code >> (total - 1 - consumed)) & 1u;
        rev[a] = (rev[a] << 1) | bit;
        ++consumed;
      }
    }
  }
  return {static_cast<int>(reverse_bits(rev[0], nbits[0])), static_cast<int>(reverse_bits(rev[1], nbits[1])),
          static_cast<int>(reverse_bits(rev[2], nbits[2]))};
}

}  // namespace fluocast::label
