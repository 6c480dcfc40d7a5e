// Alg. 5.5's B carried in the IDs (brainbow.cpp mark_large_ids()): clears the mark bit, then sets
// it on IDs with more than u_size_limit voxels. STRIP_ONLY: clears only. In place: each invocation
// touches its own voxel.
#include "label/common.glsl"

layout(r32ui, binding = 0) uniform uimage3D u_ids;
#ifndef STRIP_ONLY
layout(std430, binding = 0) readonly buffer Counts { uint counts[]; };
uniform uint u_size_limit;
#endif

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  if (outside(p)) return;
  uint id = imageLoad(u_ids, p).r & 0x7fffffffu;
#ifndef STRIP_ONLY
  if (id != 0u && counts[origin_index(id)] > u_size_limit) id |= 0x80000000u;
#endif
  imageStore(u_ids, p, uvec4(id));
}
