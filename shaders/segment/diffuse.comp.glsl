// One morphological diffusion iteration (eq. 4.8) over the listed bricks:
//   u' = u + g (δ(u) − u),  δ = max over the 26-neighbourhood and the voxel itself.
// g ∈ [0,1], so u' ∈ [u, δ]: the mask only grows and stays bounded. Default (Jacobi) reads one work
// mask and writes the other, which is deterministic and matches the CPU twin; IN_PLACE reads and
// writes one image (FluoRender's asynchronous update: converges at least as fast, order varies).
#include "segment/brick_common.glsl"

#ifdef IN_PLACE
layout(r8, binding = 0) uniform coherent image3D u_src;
#define u_dst u_src
#else
layout(r8, binding = 0) uniform readonly image3D u_src;
layout(r8, binding = 1) uniform writeonly image3D u_dst;
#endif
layout(r16, binding = 2) uniform readonly image3D u_stop;
layout(binding = 0, offset = 0) uniform atomic_uint u_changed;

void main() {
  ivec3 v;
  if (!brick_voxel(v)) return;
  float u = imageLoad(u_src, v).r;
  float g = imageLoad(u_stop, v).r;
  if (!(g > 0.0) || u >= 1.0) {
#ifndef IN_PLACE
    imageStore(u_dst, v, vec4(u));
#endif
    return;
  }
  float d = u;
  ivec3 lo = max(v - 1, ivec3(0));
  ivec3 hi = min(v + 1, u_dims - 1);
  for (int z = lo.z; z <= hi.z; ++z)
    for (int y = lo.y; y <= hi.y; ++y)
      for (int x = lo.x; x <= hi.x; ++x) d = max(d, imageLoad(u_src, ivec3(x, y, z)).r);
  float next = quantize_u8(min(u + g * (d - u), d));
  next = max(next, u);
  if (floor(next * 255.0 + 0.5) != floor(u * 255.0 + 0.5)) atomicCounterIncrement(u_changed);
  imageStore(u_dst, v, vec4(next));
}
