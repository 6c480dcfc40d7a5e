#pragma once
// Pieces of the selection scenes of the sparse and selection component tests: a channel of hashed
// u16 values and balls painted into a u8 selection mask with an unselected rim.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "core/volume.hpp"

namespace fluocast::label::test {

// Voxel i holds (i * 2654435761) >> shift (a Knuth hash: every value range shows up).
inline void fill_hashed_channel(core::Volume& channel, int shift) {
  auto c = channel.as<std::uint16_t>();
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = static_cast<std::uint16_t>((i * 2654435761u) >> shift);
  channel.compute_range();
}

// A selected ball (255) of radius r around `centre`, with a one-voxel rim of unselected voxels
// (100: u < 0.5) where nothing was painted yet.
inline void paint_ball_with_rim(core::Volume& mask, glm::dvec3 centre, double r) {
  const glm::ivec3 dims = mask.dims();
  auto m = mask.as<std::uint8_t>();
  for (int z = std::max(0, int(centre.z - r - 2)); z < std::min(dims.z, int(centre.z + r + 2)); ++z)
    for (int y = std::max(0, int(centre.y - r - 2)); y < std::min(dims.y, int(centre.y + r + 2)); ++y)
      for (int x = std::max(0, int(centre.x - r - 2)); x < std::min(dims.x, int(centre.x + r + 2)); ++x) {
        const double dist = glm::length(glm::dvec3(x, y, z) - centre);
        auto& v = m[mask.index(x, y, z)];
        if (dist < r) v = 255;
        else if (dist < r + 1.0 && v == 0) v = 100;
      }
}

}  // namespace fluocast::label::test
