// The volume pass: one ray per pixel through the visible channels of the box (SPEC §2). Depth
// mode (§3) casts all channels in one pass, blended per step; composite and layered modes run one
// pass per channel, each tone-mapped (§4) and blended into the view image by the GL blender. Writes premultiplied RGBA (no background) into the
// RGBA32F target; the finish pass composites the background. Variants: MODE_MIP (else DVR front to
// back with early termination), GRADIENTS (central differences, only when boundary extraction or
// shading needs them), SKIP_EMPTY (empty-space skipping over an occupancy grid: whole bricks in
// which every cast channel's TF is zero are stepped over, keeping the sample positions, so the
// image is unchanged), COUNT_SKIPS (tests: count skipped samples), MODE_RAW_MIP (the raw maximum
// stored value of the channel bound to unit 0, for figures), OVERLAYS (per-channel selection masks
// tint the selected voxels, SPEC §6; frames without overlays use the variants without it),
// ONE_CHANNEL (the pass casts one channel: its transfer function is loaded once per ray),
// MIP_OF_VALUE (MIP of the sample value, the transfer function applied once per ray: exact when t is
// non-decreasing in x, see VolumeRenderer::mip_of_value_exact), LABELS
// (with OVERLAYS: one channel drawn in label colours x its intensity, SPEC §7; see below).
// MODE_AUX (the overlay pass of SPEC §4:
// DVR front to back over the pass's channels writing (sum w shade, sum w, sum w depth) with w the
// opacity weights and shade the headlight term at full strength; needs GRADIENTS).
// 2D tone mapping is not done here: layer images go through compose.frag.glsl.
// tests/reference/render/ mirrors this file in double precision (without skipping).
#include "ray_setup.glsl"
#include "transfer_function.glsl"
#include "tone.glsl"

layout(location = 0) out vec4 o_color;

uniform sampler3D u_volumes[MAX_CHANNELS];
uniform int u_channel_first;   // this pass casts block channels [first, first + count): all of them in
uniform int u_channel_count;   // depth mode, one per pass in composite/layered mode
uniform float u_step;          // µm between samples
uniform float u_step_ratio;    // u_step / reference step (one voxel of the finest axis)
uniform int u_max_steps;
uniform vec3 u_texel;          // 1 / dims: one voxel in texture coordinates
uniform vec3 u_spacing;        // µm per voxel
uniform vec3 u_background;
uniform float u_depth_cue;     // fog strength, 0 = off
uniform vec2 u_depth_range;    // eye depth (µm, along the view axis) mapped to 0 and 1
uniform int u_colormap;        // MIP only: 0 = channel colours, else write the first channel's max t for a colormap

#ifdef SKIP_EMPTY
// Per brick of u_brick_size³ voxels: 1 when some cast channel of this pass may be non-transparent
// there under the current transfer functions (computed on the CPU per cast from brick min/max).
uniform usampler3D u_occupancy;
uniform vec3 u_dims;           // voxels
uniform ivec3 u_brick_dims;
uniform int u_brick_size;      // voxels per cell edge: the fine grid (volume_texture_cache.hpp) or merged (occupancy_grid.hpp)
#ifdef COUNT_SKIPS
layout(std430, binding = 1) buffer SkipCounter { uint u_skipped_samples; };
#endif
#endif

#ifdef OVERLAYS
// Selection masks (R8: u in [0,1], SPEC §6) in slots; u_mask_slot maps a block channel to its slot
// (-1: none). A voxel's colour moves towards the channel's complementary hue (u_mask_tint) by the
// filtered mask value, so the selection shows right after a stroke without changing opacity.
uniform sampler3D u_masks[MAX_MASKS];
uniform int u_mask_slot[MAX_CHANNELS];
uniform vec3 u_mask_tint[MAX_CHANNELS];
float selection_u(int c, vec3 tc) {
  int slot = u_mask_slot[c];
  return slot < 0 ? 0.0 : clamp(texture(u_masks[slot], tc).r, 0.0, 1.0);
}
#endif

#ifdef LABELS
// Labels (SPEC §7, issue #8): compact IDs (R32UI, nearest: IDs never blend) and their bright
// fluorescent colours; the labelled block channel u_label_channel draws colour(id) x its transfer
// function value, and only where a label is (0 = background stays dark). With a highlighted ID the
// others are dimmed. u_label_mip_shaded (MIP mode): the colour of the label at the ray's maximum,
// shaded by the intensity gradient there, so noisy stacks read as surfaces. CPU twin: colorize().
uniform usampler3D u_labels;
uniform samplerBuffer u_label_colors;
uniform int u_label_channel;
uniform uint u_label_highlight;
uniform int u_label_mip_shaded;
uniform float u_label_dimming;
uint label_id(vec3 tc) {
  ivec3 dims = textureSize(u_labels, 0);
  return texelFetch(u_labels, clamp(ivec3(floor(tc * vec3(dims))), ivec3(0), dims - 1), 0).r;
}
vec3 label_rgb(uint id) {
  vec3 rgb = texelFetch(u_label_colors, int(id)).rgb;
  return (u_label_highlight != 0u && id != u_label_highlight) ? rgb * u_label_dimming : rgb;
}
#endif

// CHANNEL_TF / CAST_COUNT (ONE_CHANNEL): transfer_function.glsl.

float channel_x(int c, vec3 tc) { return tf_scaled(CHANNEL_TF(c), texture(u_volumes[c], tc).r); }

#ifdef GRADIENTS
// Gradient of the scaled intensity, per µm (central differences one voxel each way).
vec3 channel_gradient(int c, vec3 tc) {
  vec3 dx = vec3(u_texel.x, 0.0, 0.0);
  vec3 dy = vec3(0.0, u_texel.y, 0.0);
  vec3 dz = vec3(0.0, 0.0, u_texel.z);
  vec3 diff = vec3(channel_x(c, tc + dx) - channel_x(c, tc - dx), channel_x(c, tc + dy) - channel_x(c, tc - dy),
                   channel_x(c, tc + dz) - channel_x(c, tc - dz));
  return diff / (2.0 * u_spacing);
}
bool needs_gradient(ChannelTf c) { return c.boundary.w > 0.5 || c.emission.z > 0.0; }
#endif

float depth_01(vec3 p) {
  return clamp((dot(p - u_eye, u_forward) - u_depth_range.x) / max(u_depth_range.y - u_depth_range.x, 1e-6), 0.0, 1.0);
}

#define RAY_TEXCOORD(p) to_texture(p)
#include "raycast_shared.glsl"

void main() {
#ifdef ONE_CHANNEL
  g_channel_tf = u_channels[u_channel_first];
#endif
  vec3 origin;
  vec3 dir;
  make_ray(gl_FragCoord.xy, origin, dir);
  float t_near;
  float t_far;
  vec4 acc = vec4(0.0);
  if (!intersect_box(origin, dir, t_near, t_far)) {  // outside the box or clipped away
    o_color = acc;
    return;
  }
  float span = t_far - t_near;
#ifdef MODE_MIP
  // Per cast channel k (block channel u_channel_first + k): indexed by the loop counter, so that a
  // one-channel pass (constant trip count) keeps them in registers instead of an indexed array.
  float t_max[MAX_CHANNELS];
#ifdef MIP_OF_VALUE
  for (int k = 0; k < MAX_CHANNELS; ++k) t_max[k] = -1.0;  // below any x: "no sample yet"
  float s_best[MAX_CHANNELS];  // where along the ray each maximum was sampled (the first on ties)
  for (int k = 0; k < MAX_CHANNELS; ++k) s_best[k] = 0.0;
#else
  for (int k = 0; k < MAX_CHANNELS; ++k) t_max[k] = 0.0;
#endif
#ifdef OVERLAYS
  float sel_max[MAX_CHANNELS];  // max of t·u: the selected share of the projection
  for (int k = 0; k < MAX_CHANNELS; ++k) sel_max[k] = 0.0;
#endif
#ifdef LABELS
  uint label_at_max = 0u;  // label of the sample holding the labelled channel's maximum
  float label_shade = 1.0;
#endif
#endif
#ifdef SKIP_EMPTY
  ivec3 known_occupied = ivec3(-1);
#endif
#ifdef MODE_RAW_MIP
  // Raw maximum projection of one channel: stored values, no transfer function.
  float raw_max = 0.0;
  for (int i = 0; i < u_max_steps; ++i) {
    float s = (float(i) + 0.5) * u_step;
    if (s >= span) break;
    raw_max = max(raw_max, texture(u_volumes[0], to_texture(origin + dir * (t_near + s))).r);
  }
  o_color = vec4(raw_max, raw_max, raw_max, 1.0);
  return;
#endif
  for (int i = 0; i < u_max_steps; ++i) {
    float s = (float(i) + 0.5) * u_step;
    if (s >= span) break;
    vec3 p = origin + dir * (t_near + s);
    vec3 tc = to_texture(p);
#ifdef SKIP_EMPTY
    ivec3 b = clamp(ivec3(floor((tc * u_dims - 0.5) / float(u_brick_size))), ivec3(0), u_brick_dims - 1);
    if (b != known_occupied) {
      if (texelFetch(u_occupancy, b, 0).r != 0u) {
        known_occupied = b;
      } else {
        // Step to the first sample past the brick's filter region (voxel coordinates [Bb, Bb + B)).
        vec3 lo = ((vec3(b * u_brick_size) + 0.5) / u_dims - 0.5) * u_extent;
        vec3 hi = ((vec3((b + 1) * u_brick_size) + 0.5) / u_dims - 0.5) * u_extent;
        vec3 inv = 1.0 / dir;
        vec3 t_exit3 = max((lo - p) * inv, (hi - p) * inv);
        float t_exit = min(min(t_exit3.x, t_exit3.y), t_exit3.z);
        int next = max(i + 1, int(ceil((s + t_exit) / u_step - 0.5 - 1e-3)));
#ifdef COUNT_SKIPS
        atomicAdd(u_skipped_samples, uint(max(min(next, int(ceil(span / u_step - 0.5))) - i, 0)));
#endif
        i = next - 1;
        continue;
      }
    }
#endif
#ifdef MODE_AUX
    if (aux_sample(acc, p, tc, dir)) break;
    continue;
#endif
#if defined(MODE_MIP) && defined(MIP_OF_VALUE)
    // t is non-decreasing in x for these channels (VolumeRenderer::mip_of_value_exact): keep max x.
    for (int k = 0; k < CAST_COUNT; ++k) {
      int c = u_channel_first + k;
      float x = channel_x(c, tc);
      if (x > t_max[k]) {
        t_max[k] = x;
        s_best[k] = s;
      }
    }
#elif defined(MODE_MIP)
    for (int k = 0; k < CAST_COUNT; ++k) {
      int c = u_channel_first + k;
      float g = 0.0;
#ifdef GRADIENTS
      if (CHANNEL_TF(c).boundary.w > 0.5) g = length(channel_gradient(c, tc));
#endif
      float t = tf_value(CHANNEL_TF(c), channel_x(c, tc), g);
#ifdef LABELS
      if (c == u_label_channel) {
        uint id = t > t_max[k] ? label_id(tc) : 0u;
        if (id != 0u) {
          t_max[k] = t;
          label_at_max = id;
          if (u_label_mip_shaded != 0) {
            vec3 grad = channel_gradient(c, tc);
            float len = length(grad);
            float d = len > 1e-6 ? abs(dot(grad / len, -dir)) : 1.0;
            label_shade = 0.35 + 0.65 * d + 0.3 * tf_pow(d, 12.0);
          }
        }
        continue;
      }
#endif
      t_max[k] = max(t_max[k], t);
#ifdef OVERLAYS
      if (t > 0.0) sel_max[k] = max(sel_max[k], t * selection_u(c, tc));
#endif
    }
#else
    vec3 rgb = vec3(0.0);
    float keep = 1.0;  // product of (1 - alpha) over the channels at this sample
    for (int k = 0; k < CAST_COUNT; ++k) {
      int c = u_channel_first + k;
      ChannelTf ch = CHANNEL_TF(c);
      float x = channel_x(c, tc);
      vec3 grad = vec3(0.0);
#ifdef GRADIENTS
      if (needs_gradient(ch)) grad = channel_gradient(c, tc);
#endif
      float t = tf_value(ch, x, length(grad));
      if (t <= 0.0) continue;
      float a = tf_alpha(ch, t, u_step_ratio) * ch.emission.y;
      vec3 color = ch.color_scale.rgb;
#ifdef OVERLAYS
      color = mix(color, u_mask_tint[c], selection_u(c, tc));
#endif
#ifdef LABELS
      if (c == u_label_channel) {
        uint id = label_id(tc);
        if (id == 0u) continue;
        color = label_rgb(id);
      }
#endif
      rgb += color * (ch.emission.x * a * t * tf_shade(ch, grad, -dir));
      keep *= 1.0 - a;
    }
    float a_step = 1.0 - keep;
    if (a_step > 0.0) {
      if (u_depth_cue > 0.0) rgb = mix(rgb, u_background * a_step, u_depth_cue * depth_01(p));
      acc.rgb += (1.0 - acc.a) * rgb;
      acc.a += (1.0 - acc.a) * a_step;
      if (acc.a >= 0.995) break;  // early ray termination
    }
#endif
  }
#if defined(MODE_MIP) && !defined(MODE_AUX)
#ifdef MIP_OF_VALUE
  // The sampled maximum, refined around its best sample within the ray's piece in the box
  // (raycast_shared.glsl mip_refine). Only where the maximum is visible (t > 0), so empty-space
  // skipping still gives the same image.
  for (int k = 0; k < CAST_COUNT; ++k) {
    int c = u_channel_first + k;
    float x_max = t_max[k];
    float t = x_max < 0.0 ? 0.0 : tf_value(CHANNEL_TF(c), x_max, 0.0);
    if (t > 0.0) t = tf_value(CHANNEL_TF(c), mip_refine(c, x_max, s_best[k], 0.0, span, origin, dir, t_near), 0.0);
    t_max[k] = t;
  }
#endif
  if (u_colormap != 0 && u_channel_count > 0) {
    // The colormap itself is a 2D pass (compose.frag.glsl): the cached layer keeps v.
    float v = t_max[0];
    acc = vec4(v, 1.0, 0.0, v > 0.0 ? 1.0 : 0.0);
  } else {
    for (int k = 0; k < CAST_COUNT; ++k) {
      int c = u_channel_first + k;
      ChannelTf ch = CHANNEL_TF(c);
#ifdef LABELS
      if (c == u_label_channel) {
        acc.rgb += label_rgb(label_at_max) * (label_shade * ch.emission.x * ch.emission.y * t_max[k]);
        acc.a = max(acc.a, ch.emission.y * t_max[k]);
        continue;
      }
#endif
#ifdef OVERLAYS
      acc.rgb += (ch.color_scale.rgb * (t_max[k] - sel_max[k]) + u_mask_tint[c] * sel_max[k]) * (ch.emission.x * ch.emission.y);
#else
      acc.rgb += ch.color_scale.rgb * (ch.emission.x * ch.emission.y * t_max[k]);
#endif
      acc.a = max(acc.a, ch.emission.y * t_max[k]);
    }
  }
#endif
  o_color = acc;
}
