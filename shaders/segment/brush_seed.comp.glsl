// Seed pass of a paint stroke (SPEC §6): per voxel of the listed bricks, project the voxel centre
// into the view the stroke was drawn on, look up the stroke raster (0 none, 1 outer, 2 inner),
// evaluate the TF value V (× tone-mapping weight) and store the stopping function g (eq. 4.9) for
// the diffusion passes; inner-region voxels with V > τ become seeds (u = 1) in both work masks.
// Voxels outside the outer region (or clipped) get g = 0, so diffusion never touches them.
#define MAX_CHANNELS 1
#include "transfer_function.glsl"
#include "segment/brick_common.glsl"

layout(binding = 0) uniform sampler3D u_channel;   // normalized stored values (R8/R16/R32F)
layout(binding = 1) uniform usampler2D u_stroke;   // R8UI coverage, row 0 = top of the view
layout(binding = 2) uniform sampler2D u_weights;   // R32F tone-mapping weights, same layout

layout(r8, binding = 0) uniform writeonly image3D u_work_a;
layout(r8, binding = 1) uniform writeonly image3D u_work_b;
layout(r16, binding = 2) uniform writeonly image3D u_stop;

uniform vec3 u_spacing;        // µm per voxel
uniform vec3 u_extent;         // dims · spacing of the whole dataset
uniform ivec3 u_offset;        // this box's first voxel in the dataset (0 unless a working box)
uniform int u_use_stroke;      // 0: every unclipped voxel is "outer" (batch growth from 3D seeds)
uniform int u_make_seeds;      // 0 for the diffusion brush and batch growth
uniform int u_use_weights;
uniform int u_need_gradient;   // boundary extraction or edge stopping on
uniform int u_perspective;
uniform vec3 u_eye;
uniform vec3 u_right;
uniform vec3 u_up;
uniform vec3 u_forward;
uniform vec2 u_half_view;
uniform ivec2 u_viewport;
uniform vec4 u_clip[6];        // keep n·p + d >= 0
uniform int u_clip_count;
uniform float u_seed_threshold;   // τ (also t₂)
uniform float u_value_falloff;    // k₂²
uniform float u_edge_falloff;     // k₁², 0 = off
uniform float u_edge_threshold;   // t₁
uniform int u_cutoff;             // 3σ cut-off

const float kThreeSigma = 2.1213203;  // 3σ of exp(-d²/k²) is 3k/√2

float scaled_at(ivec3 v) {
  return tf_scaled(u_channels[0], texelFetch(u_channel, clamp(v, ivec3(0), u_dims - 1), 0).r);
}

float falloff(float d, float k2) {
  if (u_cutoff != 0 && d > kThreeSigma * sqrt(k2)) return 0.0;
  return exp(-d * d / k2);
}

// eq. 4.9 with FluoRender's knobs; transparent voxels (V = 0) always stop the growth.
float stopping(float value, float grad_voxel) {
  if (!(value > 0.0)) return 0.0;
  float g2 = 1.0;
  if (value < u_seed_threshold) g2 = u_value_falloff > 0.0 ? falloff(u_seed_threshold - value, u_value_falloff) : 0.0;
  float g1 = 1.0;
  if (u_edge_falloff > 0.0 && grad_voxel >= u_edge_threshold) g1 = falloff(grad_voxel - u_edge_threshold, u_edge_falloff);
  return g1 * g2;
}

void main() {
  ivec3 v;
  if (!brick_voxel(v)) return;
  vec3 world = (vec3(v + u_offset) + 0.5) * u_spacing - 0.5 * u_extent;

  uint coverage = 1u;
  float weight = 1.0;
  for (int i = 0; i < u_clip_count; ++i) {
    if (dot(u_clip[i].xyz, world) + u_clip[i].w < 0.0) coverage = 0u;
  }
  if (coverage != 0u && u_use_stroke != 0) {
    vec3 d = world - u_eye;
    vec2 ndc = vec2(dot(d, u_right), dot(d, u_up));
    bool visible = true;
    if (u_perspective != 0) {
      float z = dot(d, u_forward);
      visible = z > 1e-6;
      ndc /= max(z, 1e-6) * u_half_view;
    } else {
      ndc /= u_half_view;
    }
    vec2 pixel = vec2((ndc.x + 1.0) * 0.5 * float(u_viewport.x), (1.0 - ndc.y) * 0.5 * float(u_viewport.y));
    ivec2 p = ivec2(floor(pixel));
    if (!visible || any(lessThan(p, ivec2(0))) || any(greaterThanEqual(p, u_viewport))) {
      coverage = 0u;
    } else {
      coverage = texelFetch(u_stroke, p, 0).r;
      if (u_use_weights != 0) weight = texelFetch(u_weights, p, 0).r;
    }
  }

  float g = 0.0;
  if (coverage != 0u) {
    ChannelTf c = u_channels[0];
    float x = scaled_at(v);
    float grad_voxel = 0.0;
    float grad_um = 0.0;
    if (u_need_gradient != 0) {
      vec3 diff = vec3(scaled_at(v + ivec3(1, 0, 0)) - scaled_at(v - ivec3(1, 0, 0)),
                       scaled_at(v + ivec3(0, 1, 0)) - scaled_at(v - ivec3(0, 1, 0)),
                       scaled_at(v + ivec3(0, 0, 1)) - scaled_at(v - ivec3(0, 0, 1)));
      grad_voxel = 0.5 * length(diff);
      grad_um = 0.5 * length(diff / u_spacing);
    }
    float value = tf_value(c, x, grad_um) * weight;
    g = stopping(value, grad_voxel);
    if (u_make_seeds != 0 && coverage == 2u && value > u_seed_threshold) {
      imageStore(u_work_a, v, vec4(1.0));
      imageStore(u_work_b, v, vec4(1.0));
    }
  }
  imageStore(u_stop, v, vec4(quantize_u16(g)));
}
