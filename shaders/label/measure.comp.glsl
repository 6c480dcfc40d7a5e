// The feature measure M of Alg. 5.4 (feature_measure.cpp): MEASURE_GRADIENT for eq. 5.1,
// MEASURE_CELL for eqs. 5.2–5.5 over the anisotropic 5×5×3 ellipsoid.
#include "label/common.glsl"

layout(binding = 0) uniform sampler3D u_intensity;
layout(rgba32f, binding = 1) uniform readonly image3D u_gradient;
layout(r32f, binding = 2) uniform writeonly image3D u_measure;

uniform float u_sigma;
uniform float u_t1, u_k1, u_k2, u_t3, u_k3, u_k4;

float value_at(ivec3 p) { return texelFetch(u_intensity, clamp(p, ivec3(0), u_dims - 1), 0).r; }
vec3 gradient_at(ivec3 p) { return imageLoad(u_gradient, clamp(p, ivec3(0), u_dims - 1)).xyz; }

void main() {
  ivec3 p = ivec3(gl_GlobalInvocationID);
  if (outside(p)) return;
#ifdef MEASURE_GRADIENT
  // No gradient texture for eq. 5.1: the differences are taken here (same formula).
  vec3 g = vec3(value_at(p + ivec3(1, 0, 0)) - value_at(p - ivec3(1, 0, 0)),
                value_at(p + ivec3(0, 1, 0)) - value_at(p - ivec3(0, 1, 0)),
                value_at(p + ivec3(0, 0, 1)) - value_at(p - ivec3(0, 0, 1))) * 0.5;
  float g2 = g.x * g.x + g.y * g.y + g.z * g.z;
  float m = exp(-g2 * (1.0 / (u_sigma * u_sigma)));
#else
  vec3 g = gradient_at(p);
  float sum_v = 0.0;
  vec3 sum_g = vec3(0.0);
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        if (36 * dx * dx + 36 * dy * dy + 100 * dz * dz > 225) continue;
        ivec3 q = p + ivec3(dx, dy, dz);
        sum_v += value_at(q);
        sum_g += gradient_at(q);
      }
  const float n = 39.0;
  float mean_v = sum_v / n;
  float avg_len = sqrt(sum_g.x * sum_g.x + sum_g.y * sum_g.y + sum_g.z * sum_g.z);
  vec3 avg_dir = avg_len > 1e-12 ? sum_g / avg_len : vec3(0.0);
  float dev = 0.0;
  float gvar = 0.0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        if (36 * dx * dx + 36 * dy * dy + 100 * dz * dz > 225) continue;
        ivec3 q = p + ivec3(dx, dy, dz);
        dev += abs(value_at(q) - mean_v);
        vec3 gk = gradient_at(q);
        float mag = sqrt(gk.x * gk.x + gk.y * gk.y + gk.z * gk.z);
        if (mag > 0.0) gvar += mag * (1.0 - dot(avg_dir, gk) / mag);
      }
  dev /= n;
  gvar /= n;
  float value = value_at(p);
  float gm = sqrt(g.x * g.x + g.y * g.y + g.z * g.z);
  float m1 = value < u_t1 ? exp(-(value - u_t1) * (value - u_t1) / (u_k1 * u_k1)) : 1.0;
  float m2 = exp(-dev * dev / (u_k2 * u_k2));
  float m3 = gm < u_t3 ? 1.0 : exp(-(gm - u_t3) * (gm - u_t3) / (u_k3 * u_k3));
  float m4 = exp(-gvar * gvar / (u_k4 * u_k4));
  float m = m1 * m2 * m3 * m4;
#endif
  imageStore(u_measure, p, vec4(m));
}
