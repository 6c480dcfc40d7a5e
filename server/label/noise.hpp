#pragma once
// The seeded 4D noise of Alg. 5.4: a sample per (voxel, iteration, seed) from an integer hash, so
// the CPU and the GLSL twin (shaders/label/noise.glsl) give bit-identical values and a seed
// reproduces a run exactly.
#include <cstdint>

namespace fluocast::label {

// Chris Wellons' "lowbias32" integer hash: full avalanche, cheap on GPUs.
constexpr std::uint32_t hash32(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

// Uniform in [0, 1) with 24 bits, exactly representable in float on both sides.
inline float noise4(std::uint32_t x, std::uint32_t y, std::uint32_t z, std::uint32_t iteration, std::uint32_t seed) {
  const std::uint32_t h = hash32(x ^ hash32(y ^ hash32(z ^ hash32(iteration ^ hash32(seed)))));
  return static_cast<float>(h >> 8) * (1.0f / 16777216.0f);
}

}  // namespace fluocast::label
