// Voxels per ID, indexed by the ID's origin voxel (brainbow.cpp count_ids()).
#include "label/common.glsl"

layout(r32ui, binding = 0) uniform readonly uimage3D u_ids;
layout(std430, binding = 0) buffer Counts { uint counts[]; };

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  if (outside(p)) return;
  uint id = imageLoad(u_ids, p).r & 0x7fffffffu;  // ignore the large-component mark
  if (id != 0u) atomicAdd(counts[origin_index(id)], 1u);
}
