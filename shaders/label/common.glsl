// Shared by the label compute shaders; the C++ twins are server/label/noise.hpp and id_shuffle.cpp.
layout(local_size_x = 8, local_size_y = 8, local_size_z = 4) in;

uniform ivec3 u_dims;   // volume size in voxels
uniform ivec3 u_bits;   // padded bits per axis of the ID shuffle grid (Alg. 5.3)

bool outside(ivec3 p) { return any(greaterThanEqual(p, u_dims)); }
int linear_index(ivec3 p) { return (p.z * u_dims.y + p.y) * u_dims.x + p.x; }

uint reverse_low_bits(uint v, int bits) {
  return bits == 0 ? 0u : bitfieldReverse(v) >> uint(32 - bits);
}

// I' of Alg. 5.3: reversed axis indices interleaved most significant bit first, x, y, z.
uint interleaved(ivec3 p) {
  uint rx = reverse_low_bits(uint(p.x), u_bits.x);
  uint ry = reverse_low_bits(uint(p.y), u_bits.y);
  uint rz = reverse_low_bits(uint(p.z), u_bits.z);
  int rounds = max(u_bits.x, max(u_bits.y, u_bits.z));
  uint code = 0u;
  for (int r = 0; r < rounds; ++r) {
    if (r < u_bits.x) code = (code << 1) | ((rx >> uint(u_bits.x - 1 - r)) & 1u);
    if (r < u_bits.y) code = (code << 1) | ((ry >> uint(u_bits.y - 1 - r)) & 1u);
    if (r < u_bits.z) code = (code << 1) | ((rz >> uint(u_bits.z - 1 - r)) & 1u);
  }
  return code;
}

uint id_count() { return 1u << uint(u_bits.x + u_bits.y + u_bits.z); }
uint shuffled_id(ivec3 p) { return id_count() - interleaved(p); }

// The voxel that started with this ID (inverse of shuffled_id), as a linear index.
int origin_index(uint id) {
  uint code = id_count() - id;
  int total = u_bits.x + u_bits.y + u_bits.z;
  int rounds = max(u_bits.x, max(u_bits.y, u_bits.z));
  uint r3[3] = uint[3](0u, 0u, 0u);
  int consumed = 0;
  for (int r = 0; r < rounds; ++r) {
    for (int a = 0; a < 3; ++a) {
      if (r < u_bits[a]) {
        r3[a] = (r3[a] << 1) | ((code >> uint(total - 1 - consumed)) & 1u);
        ++consumed;
      }
    }
  }
  ivec3 p = ivec3(int(reverse_low_bits(r3[0], u_bits.x)), int(reverse_low_bits(r3[1], u_bits.y)),
                  int(reverse_low_bits(r3[2], u_bits.z)));
  return linear_index(p);
}

// lowbias32 and the 4D noise of Alg. 5.4, bit-identical to noise.hpp.
uint hash32(uint x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}
float noise4(uvec3 p, uint iteration, uint seed) {
  uint h = hash32(p.x ^ hash32(p.y ^ hash32(p.z ^ hash32(iteration ^ hash32(seed)))));
  return float(h >> 8u) * (1.0 / 16777216.0);
}
