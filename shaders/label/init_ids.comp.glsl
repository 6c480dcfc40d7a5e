// Initial IDs (Alg. 5.3): shuffled where the normalized intensity reaches the threshold, else 0.
#include "label/common.glsl"

layout(binding = 0) uniform sampler3D u_intensity;  // R32F, normalized [0,1]
layout(r32ui, binding = 1) uniform writeonly uimage3D u_ids;
uniform float u_threshold;
#ifdef FROM_MASK
layout(r32ui, binding = 2) uniform readonly uimage3D u_mask;  // CCL input: nonzero = foreground
#endif

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  if (outside(p)) return;
#ifdef FROM_MASK
  bool foreground = imageLoad(u_mask, p).r != 0u;
#else
  bool foreground = texelFetch(u_intensity, p, 0).r >= u_threshold;
#endif
  imageStore(u_ids, p, uvec4(foreground ? shuffled_id(p) : 0u));
}
