#pragma once
// ID shuffling (thesis Alg. 5.2/5.3, SPEC §7): every voxel's initial ID comes from its grid index so
// that IDs are spread evenly (large IDs on a coarse lattice, the next smaller ones as far away as
// possible). Each axis is padded to 2^nᵢ; I′ᵢ = reverse_bits(Iᵢ, nᵢ); I′ = interleave_bits(I′ₓ, I′_y,
// I′_z) most significant bit first, x before y before z, an axis dropping out once its bits are used;
// ID = N − I′ with N = Π 2^nᵢ, so IDs lie in [1, N] and 0 stays background.
// The same arithmetic is in shaders/label/id_shuffle.glsl.
#include <cstdint>

#include <glm/vec3.hpp>

#include "core/result.hpp"

namespace fluocast::label {

// Smallest n with 2^n >= extent (extent 1 -> 0 bits).
int bits_for_extent(int extent);
// The low `bits` bits of value in reverse order.
std::uint32_t reverse_bits(std::uint32_t value, int bits);

class ShuffleGrid {
 public:
  // Needs positive dims and at most 30 padded bits in total (IDs fit a uint32 with 0 free and
  // bit 31 left for the size-constraint mark).
  static core::Result<ShuffleGrid> create(glm::ivec3 dims);

  glm::ivec3 dims() const { return dims_; }
  glm::ivec3 bits() const { return bits_; }
  int total_bits() const { return bits_.x + bits_.y + bits_.z; }
  // N = 2^total_bits: the largest ID.
  std::uint32_t id_count() const { return std::uint32_t{1} << total_bits(); }

  std::uint32_t interleaved(glm::ivec3 voxel) const;  // I′
  std::uint32_t id_at(glm::ivec3 voxel) const { return id_count() - interleaved(voxel); }
  // Inverse: the (padded-grid) voxel that starts with this ID. IDs in [1, N] only.
  glm::ivec3 origin_of(std::uint32_t id) const;

 private:
  ShuffleGrid(glm::ivec3 dims, glm::ivec3 bits) : dims_(dims), bits_(bits) {}
  glm::ivec3 dims_;
  glm::ivec3 bits_;
};

}  // namespace fluocast::label
