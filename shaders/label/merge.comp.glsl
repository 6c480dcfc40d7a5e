// One synchronous ID-merging iteration (Alg. 5.4/5.5; brainbow.cpp merge_iteration()): reads
// u_ids_in, writes every voxel of u_ids_out. Voxels whose ID carries the large-component mark
// (bit 31, set by mark.comp.glsl) stay fixed; the plain maximum then prefers marked IDs.
// MEASURE_ONE: M = 1 (connected components). COUNT_CHANGES: counts changed voxels (convergence).
#include "label/common.glsl"

layout(r32ui, binding = 0) uniform readonly uimage3D u_ids_in;
layout(r32ui, binding = 1) uniform writeonly uimage3D u_ids_out;
layout(r32f, binding = 2) uniform readonly image3D u_measure;
layout(std430, binding = 1) buffer Changed { uint changed; };

uniform uint u_seed;
uniform uint u_iteration;

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  if (outside(p)) return;
  uint own = imageLoad(u_ids_in, p).r;
  uint best = own;
  if (own != 0u && (own & 0x80000000u) == 0u) {
#ifdef MEASURE_ONE
    bool merge = true;
#else
    bool merge = imageLoad(u_measure, p).r > noise4(uvec3(p), u_iteration, u_seed);
#endif
    if (merge) {
      ivec3 lo = max(p - 1, ivec3(0));
      ivec3 hi = min(p + 1, u_dims - 1);
      for (int z = lo.z; z <= hi.z; ++z)
        for (int y = lo.y; y <= hi.y; ++y)
          for (int x = lo.x; x <= hi.x; ++x) best = max(best, imageLoad(u_ids_in, ivec3(x, y, z)).r);
    }
  }
  imageStore(u_ids_out, p, uvec4(best));
#ifdef COUNT_CHANGES
  if (best != own) atomicAdd(changed, 1u);
#endif
}
