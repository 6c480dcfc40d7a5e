// The volume pass of one brick (render/brick_renderer.cpp): the same rays, sample positions and
// optics as raycast.frag.glsl, restricted to the samples whose position lies in this brick's core
// box, read from the brick's texture (core + apron, so filtering and gradients are seamless).
// Sample i of a ray sits at t_near + (i + 0.5) * step with t_near of the whole (clipped) volume,
// so every sample belongs to exactly one brick and bricks tile each ray without gaps. Bricks are
// drawn front to back; DVR output is premultiplied and blended "under" (ONE_MINUS_DST_ALPHA, ONE),
// MIP outputs t of one channel in .r (blended with MAX) and is resolved by brick_resolve.frag.glsl.
// Variants: MODE_MIP, GRADIENTS, MODE_RAW_MIP (raw stored maximum of the channel on unit 0),
// ONE_CHANNEL and the TF_* specializations of transfer_function.glsl (as raycast.frag.glsl: the
// pass's transfer function read once per ray, and no code for features no channel of it uses),
// OVERLAYS (selection tint, SPEC §6: the mask's brick of the same layout per masked channel; DVR
// mixes the colour towards the tint, MIP also outputs max(t·u) in .g for the resolve pass),
// LABELS (with OVERLAYS: the labelled channel in label colours, SPEC §7, as raycast.frag.glsl:
// this brick's IDs, nearest; MIP of that channel writes (colour of the label at the maximum x
// shade, t) with depth 1 / (1 + t), so the depth test keeps the largest t over the bricks),
// MODE_AUX (the overlay pass of SPEC §4 over the pass's channels, as raycast.frag.glsl's: writes
// (sum w shade, sum w, sum w depth, sum w), blended "under" like DVR; needs GRADIENTS),
// SKIP_EMPTY (empty-space skipping inside the brick over the pass's occupancy cells, as
// raycast.frag.glsl's: samples in cells where every channel of the pass is transparent are
// stepped over, the others keep their positions, so the image is unchanged; COUNT_SKIPS counts them).
#include "ray_setup.glsl"
#include "transfer_function.glsl"

layout(location = 0) out vec4 o_color;

uniform sampler3D u_volumes[MAX_CHANNELS];  // this brick's texture per block channel
uniform int u_channel_first;
uniform int u_channel_count;
uniform float u_step;
uniform float u_step_ratio;
uniform int u_max_steps;
uniform vec3 u_spacing;
uniform vec3 u_background;
uniform float u_depth_cue;
uniform vec2 u_depth_range;
uniform vec3 u_dims;       // voxels of the whole volume
uniform vec3 u_core_lo;    // this brick's owned voxels [lo, hi)
uniform vec3 u_core_hi;
uniform vec3 u_tex_lo;     // first voxel stored in the brick texture
uniform vec3 u_tex_size;   // voxels stored per axis
uniform int u_mip_refine;  // MIP: refine the maximum (VolumeRenderer's MIP_OF_VALUE condition holds)

#ifdef OVERLAYS
uniform sampler3D u_masks[MAX_MASKS];   // this brick's mask texture per slot
uniform int u_mask_slot[MAX_CHANNELS];  // per block channel: its slot, -1 none (or nothing selected here)
uniform vec3 u_mask_tint[MAX_CHANNELS];
float selection_u(int c, vec3 tc) {
  int slot = u_mask_slot[c];
  return slot < 0 ? 0.0 : clamp(texture(u_masks[slot], tc).r, 0.0, 1.0);
}
#endif

#ifdef LABELS
uniform usampler3D u_labels;     // this brick's IDs (core + apron), R32UI
uniform int u_label_present;     // 0: no label in this brick (every ID reads 0, nothing bound)
uniform samplerBuffer u_label_colors;
uniform int u_label_channel;
uniform uint u_label_highlight;
uniform int u_label_mip_shaded;
uniform float u_label_dimming;
// The voxel the whole-volume variant fetches for p (nearest), read from this brick's texture.
uint label_id(vec3 p) {
  if (u_label_present == 0) return 0u;
  ivec3 voxel = clamp(ivec3(floor(to_texture(p) * u_dims)), ivec3(0), ivec3(u_dims) - 1) - ivec3(u_tex_lo);
  return texelFetch(u_labels, clamp(voxel, ivec3(0), ivec3(u_tex_size) - 1), 0).r;
}
vec3 label_rgb(uint id) {
  vec3 rgb = texelFetch(u_label_colors, int(id)).rgb;
  return (u_label_highlight != 0u && id != u_label_highlight) ? rgb * u_label_dimming : rgb;
}
#endif

// CHANNEL_TF / CAST_COUNT (ONE_CHANNEL): transfer_function.glsl.

#if !defined(MODE_MIP) && !defined(MODE_RAW_MIP) && !defined(MODE_AUX)
// DVR: the layer image the bricks in front of this one wrote (read after a texture barrier; each
// brick's draw writes a pixel once), so a ray those bricks made opaque stops where the whole ray
// would, instead of marching every brick behind.
uniform sampler2D u_destination;
uniform int u_read_destination;
#endif

vec3 brick_tc(vec3 p) { return ((p / u_extent + 0.5) * u_dims - u_tex_lo) / u_tex_size; }

#ifdef SKIP_EMPTY
// The pass's occupancy over the whole volume (render/brick_occupancy.hpp): 1 where some channel of
// the pass may be visible; cell b holds the samples at voxel coordinates (tc x dims) in
// [bB + 0.5, (b + 1)B + 0.5), B = u_cell_size, as the whole path's grid.
uniform usampler3D u_occupancy;
uniform ivec3 u_cell_dims;
uniform int u_cell_size;
#ifdef COUNT_SKIPS
layout(std430, binding = 1) buffer SkipCounter { uint u_skipped_samples; };
#endif
ivec3 g_known_cell = ivec3(-1);  // the last cell found occupied
// Sample i (at p) when its cell may be visible, else the first sample past the cell.
int next_visible_sample(int i, vec3 p, vec3 dir, int last) {
  vec3 v = (p / u_extent + 0.5) * u_dims;
  ivec3 b = clamp(ivec3(floor((v - 0.5) / float(u_cell_size))), ivec3(0), u_cell_dims - 1);
  if (b == g_known_cell) return i;
  if (texelFetch(u_occupancy, b, 0).r != 0u) {
    g_known_cell = b;
    return i;
  }
  vec3 lo = ((vec3(b * u_cell_size) + 0.5) / u_dims - 0.5) * u_extent;
  vec3 hi = ((vec3((b + 1) * u_cell_size) + 0.5) / u_dims - 0.5) * u_extent;
  vec3 inv = 1.0 / dir;
  vec3 t_exit3 = max((lo - p) * inv, (hi - p) * inv);
  float t_exit = min(min(t_exit3.x, t_exit3.y), t_exit3.z);
  float s = (float(i) + 0.5) * u_step;
  int next = max(i + 1, int(ceil((s + t_exit) / u_step - 0.5 - 1e-3)));
#ifdef COUNT_SKIPS
  atomicAdd(u_skipped_samples, uint(max(min(next, last) - i, 0)));
#endif
  return next;
}
// In a sample loop over i: moves on to the next sample that may be visible.
#define SKIP_EMPTY_CELLS(i, p)                              \
  {                                                         \
    int next_sample = next_visible_sample(i, p, dir, last); \
    if (next_sample != i) {                                 \
      i = next_sample - 1;                                  \
      continue;                                             \
    }                                                       \
  }
#else
#define SKIP_EMPTY_CELLS(i, p)
#endif

float channel_x(int c, vec3 tc) { return tf_scaled(CHANNEL_TF(c), texture(u_volumes[c], tc).r); }

#ifdef GRADIENTS
vec3 channel_gradient(int c, vec3 tc) {
  vec3 texel = 1.0 / u_tex_size;
  vec3 dx = vec3(texel.x, 0.0, 0.0);
  vec3 dy = vec3(0.0, texel.y, 0.0);
  vec3 dz = vec3(0.0, 0.0, texel.z);
  vec3 diff = vec3(channel_x(c, tc + dx) - channel_x(c, tc - dx), channel_x(c, tc + dy) - channel_x(c, tc - dy),
                   channel_x(c, tc + dz) - channel_x(c, tc - dz));
  return diff / (2.0 * u_spacing);
}
bool needs_gradient(ChannelTf c) { return c.boundary.w > 0.5 || c.emission.z > 0.0; }
#endif

float depth_01(vec3 p) {
  return clamp((dot(p - u_eye, u_forward) - u_depth_range.x) / max(u_depth_range.y - u_depth_range.x, 1e-6), 0.0, 1.0);
}

#define RAY_TEXCOORD(p) brick_tc(p)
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
  o_color = vec4(0.0);
#if defined(LABELS) && defined(MODE_MIP)
  // The labelled channel's MIP pass neither blends nor may leave an unwritten depth: pixels of
  // rays that miss this brick keep what earlier bricks wrote.
  bool keep_pixel = u_channel_first == u_label_channel;
#else
  bool keep_pixel = false;
#endif
  if (!intersect_box(origin, dir, t_near, t_far)) {
    if (keep_pixel) discard;
    return;
  }
  // This brick's piece of the ray: its core box, computed from the same integer voxel bounds the
  // neighbours use, so a shared face gives bit-identical ray parameters on both sides.
  float b_near = -3.0e38;
  float b_far = 3.0e38;
  slab(origin, dir, (u_core_lo / u_dims - 0.5) * u_extent, (u_core_hi / u_dims - 0.5) * u_extent, b_near, b_far);
  float seg0 = max(t_near, b_near);
  float seg1 = min(t_far, b_far);
  if (seg1 <= seg0) {
    if (keep_pixel) discard;
    return;
  }
  int first = max(0, int(ceil((seg0 - t_near) / u_step - 0.5)));
  int last = min(u_max_steps, int(ceil((seg1 - t_near) / u_step - 0.5)));  // exclusive
#ifdef MODE_RAW_MIP
  float raw_max = 0.0;
  for (int i = first; i < last; ++i) {
    vec3 p = origin + dir * (t_near + (float(i) + 0.5) * u_step);
    raw_max = max(raw_max, texture(u_volumes[0], brick_tc(p)).r);
  }
  o_color = vec4(raw_max, raw_max, raw_max, 1.0);
  return;
#else
#ifdef MODE_MIP
  int c = u_channel_first;
#ifdef LABELS
  if (c == u_label_channel) {
    // The label at the strict maximum of t along this piece of the ray (the front-most on ties).
    float best = 0.0;
    uint best_id = 0u;
    float shade = 1.0;
    for (int i = first; i < last; ++i) {
      vec3 p = origin + dir * (t_near + (float(i) + 0.5) * u_step);
      SKIP_EMPTY_CELLS(i, p)
      vec3 tc = brick_tc(p);
      float g = 0.0;
      if (CHANNEL_TF(c).boundary.w > 0.5) g = length(channel_gradient(c, tc));
      float t = tf_value(CHANNEL_TF(c), channel_x(c, tc), g);
      uint id = t > best ? label_id(p) : 0u;
      if (id != 0u) {
        best = t;
        best_id = id;
        if (u_label_mip_shaded != 0) {
          vec3 grad = channel_gradient(c, tc);
          float len = length(grad);
          float d = len > 1e-6 ? abs(dot(grad / len, -dir)) : 1.0;
          shade = 0.35 + 0.65 * d + 0.3 * tf_pow(d, 12.0);
        }
      }
    }
    if (best_id == 0u) discard;
    gl_FragDepth = 1.0 / (1.0 + best);
    o_color = vec4(label_rgb(best_id) * shade, best);
    return;
  }
#endif
  float t_max = 0.0;
  float sel_max = 0.0;  // max of t·u: the selected share of the projection
  if (u_mip_refine != 0) {
    // t non-decreasing in x, no boundary, no selection: the maximum of x, refined around its best
    // sample as raycast.frag.glsl (MIP_OF_VALUE), the looks clamped to this brick's piece of the ray.
    float x_max = -1.0;
    float s_best = 0.0;
    for (int i = first; i < last; ++i) {
      float s = (float(i) + 0.5) * u_step;
      vec3 p = origin + dir * (t_near + s);
      SKIP_EMPTY_CELLS(i, p)
      float x = channel_x(c, brick_tc(p));
      if (x > x_max) {
        x_max = x;
        s_best = s;
      }
    }
    float t = x_max < 0.0 ? 0.0 : tf_value(CHANNEL_TF(c), x_max, 0.0);
    if (t > 0.0) t = tf_value(CHANNEL_TF(c), mip_refine(c, x_max, s_best, seg0 - t_near, seg1 - t_near, origin, dir, t_near), 0.0);
    o_color = vec4(t, 0.0, 0.0, 0.0);
    return;
  }
  for (int i = first; i < last; ++i) {
    vec3 p = origin + dir * (t_near + (float(i) + 0.5) * u_step);
    SKIP_EMPTY_CELLS(i, p)
    vec3 tc = brick_tc(p);
    float g = 0.0;
#ifdef GRADIENTS
    if (CHANNEL_TF(c).boundary.w > 0.5) g = length(channel_gradient(c, tc));
#endif
    float t = tf_value(CHANNEL_TF(c), channel_x(c, tc), g);
    t_max = max(t_max, t);
#ifdef OVERLAYS
    if (t > 0.0) sel_max = max(sel_max, t * selection_u(c, tc));
#endif
  }
  o_color = vec4(t_max, sel_max, 0.0, 0.0);
#elif defined(MODE_AUX)
  vec4 acc = vec4(0.0);
  for (int i = first; i < last; ++i) {
    vec3 p = origin + dir * (t_near + (float(i) + 0.5) * u_step);
    SKIP_EMPTY_CELLS(i, p)
    if (aux_sample(acc, p, brick_tc(p), dir)) break;
  }
  // .a carries the weight so the "under" blend of the bricks weighs each by what is left in front.
  o_color = vec4(acc.xyz, acc.y);
#else
  // Early ray termination at the whole ray's opacity 0.995: behind the front bricks' opacity a,
  // this piece stops once 1 - (1 - a)(1 - acc.a) reaches it.
  float behind = 1.0;  // transmittance the front bricks left
  if (u_read_destination != 0) behind = 1.0 - texelFetch(u_destination, ivec2(gl_FragCoord.xy), 0).a;
  if (behind <= 0.005) return;  // writes 0: the blend keeps the pixel
  float stop_at = behind < 1.0 ? 1.0 - 0.005 / behind : 0.995;
  vec4 acc = vec4(0.0);
  for (int i = first; i < last; ++i) {
    vec3 p = origin + dir * (t_near + (float(i) + 0.5) * u_step);
    SKIP_EMPTY_CELLS(i, p)
    vec3 tc = brick_tc(p);
    vec3 rgb = vec3(0.0);
    float keep = 1.0;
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
        uint id = label_id(p);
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
      if (acc.a >= stop_at) break;
    }
  }
  o_color = acc;
#endif
#endif
}
