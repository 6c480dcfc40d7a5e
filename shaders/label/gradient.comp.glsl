// Central differences in voxel units with clamped coordinates (feature_measure.cpp gradients()).
#include "label/common.glsl"

layout(binding = 0) uniform sampler3D u_intensity;
layout(rgba32f, binding = 1) uniform writeonly image3D u_gradient;

float value_at(ivec3 p) { return texelFetch(u_intensity, clamp(p, ivec3(0), u_dims - 1), 0).r; }

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  if (outside(p)) return;
  vec3 g = vec3(value_at(p + ivec3(1, 0, 0)) - value_at(p - ivec3(1, 0, 0)),
                value_at(p + ivec3(0, 1, 0)) - value_at(p - ivec3(0, 1, 0)),
                value_at(p + ivec3(0, 0, 1)) - value_at(p - ivec3(0, 0, 1))) * 0.5;
  imageStore(u_gradient, p, vec4(g, 0.0));
}
