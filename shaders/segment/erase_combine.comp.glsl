// Eraser (SPEC §6): subtract the stroke's selection from the channel mask over the listed bricks,
// on the u8 grid: m' = max(m − e, 0).
#include "segment/brick_common.glsl"

layout(r8, binding = 0) uniform image3D u_mask;
layout(r8, binding = 1) uniform readonly image3D u_erase;

void main() {
  ivec3 v;
  if (!brick_voxel(v)) return;
  float m = floor(imageLoad(u_mask, v).r * 255.0 + 0.5);
  float e = floor(imageLoad(u_erase, v).r * 255.0 + 0.5);
  imageStore(u_mask, v, vec4(max(m - e, 0.0) / 255.0));
}
