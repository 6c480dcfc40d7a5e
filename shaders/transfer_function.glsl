// SPEC §2 transfer function, evaluated per sample. The ONE definition shared by every volume pass;
// tests/reference/ mirrors it line by line in double precision.
// Specializations (VolumeRenderer::tf_features sets them when every channel of the pass has the
// feature off; each removes only code that cannot change a result there, so images stay the same
// bit for bit): TF_PLAIN_WINDOW (thresholds 0 and 1, not inverted: the window test never cuts),
// TF_NO_BOUNDARY, TF_GAMMA_ONE, TF_ALPHA_POWER_ONE, TF_NO_SHADING. llvmpipe evaluates both sides
// of a per-channel condition with masks, so the generic code pays for every feature at every sample
// (the plain DVR loop is about 2x faster without them).
#ifndef MAX_CHANNELS
#define MAX_CHANNELS 4
#endif

struct ChannelTf {
  vec4 color_scale;  // rgb colour, intensity scale (SPEC §1)
  vec4 window;       // low threshold, high threshold, soft edge width, invert (0/1)
  vec4 boundary;     // b_low, b_high, b_max, boundary on (0/1)
  vec4 tone;         // offset low, offset high, gamma, alpha power
  vec4 emission;     // luminance, alpha slider, shading strength (0 = off), shininess
};

layout(std140, binding = 0) uniform ChannelBlock {
  ChannelTf u_channels[MAX_CHANNELS];
};

// b^e for b >= 0 without pow's undefined corner (0^e); 0 stays 0.
float tf_pow(float b, float e) { return b > 0.0 ? exp2(e * log2(b)) : 0.0; }

// Normalized stored value -> x = scale * r in [0,1]; NaN becomes 0 and ±Inf saturate.
float tf_scaled(ChannelTf c, float stored) {
  float x = c.color_scale.w * stored;
  if (isnan(x)) x = 0.0;
  return clamp(x, 0.0, 1.0);
}

// x (already scaled), gradient magnitude g (per µm) -> t in [0,1]; 0 = transparent.
float tf_value(ChannelTf c, float x, float g) {
#ifndef TF_PLAIN_WINDOW
  if (c.window.w > 0.5) x = 1.0 - x;
  float lo = c.window.x;
  float hi = c.window.y;
  float w = c.window.z;
  if (x < lo - w || x > hi + w) return 0.0;
  if (x < lo) x *= (x - (lo - w)) / w;  // here w > 0, since lo - w <= x < lo
  if (x > hi) x *= ((hi + w) - x) / w;
#endif
#ifndef TF_NO_BOUNDARY
  if (c.boundary.w > 0.5) {
    float b_low = c.boundary.x;
    float b_high = c.boundary.y;
    float b_max = c.boundary.z;
    float f;
    if (g < b_low) {
      f = g / b_low;
    } else {
      float q = min(5.0 * (g - b_low) * (b_max - b_high) / max(b_max * (b_high - b_low), 1e-6), 1e6);
      f = 1.0 + q * q;
    }
    x *= f;
  }
#endif
  float u = clamp((x - c.tone.x) / max(c.tone.y - c.tone.x, 1e-6), 0.0, 1.0);
#ifdef TF_GAMMA_ONE
  return u;
#else
  return c.tone.z == 1.0 ? u : tf_pow(u, 1.0 / c.tone.z);  // the default gamma needs no pow
#endif
}

// Opacity of one step: a = t^p, corrected for the step length (ratio = step / reference step).
float tf_alpha(ChannelTf c, float t, float step_ratio) {
#ifdef TF_ALPHA_POWER_ONE
  float a = clamp(t, 0.0, 1.0);
#else
  float a = clamp(c.tone.w == 1.0 ? t : tf_pow(t, c.tone.w), 0.0, 1.0);
#endif
  return step_ratio == 1.0 ? a : 1.0 - tf_pow(1.0 - a, step_ratio);
}

// Headlight Phong-like factor on the gradient; 1 where the gradient vanishes (no normal).
float tf_shade(ChannelTf c, vec3 grad, vec3 to_eye) {
#ifdef TF_NO_SHADING
  return 1.0;
#else
  float k = c.emission.z;
  float len = length(grad);
  if (k <= 0.0 || !(len > 1e-6)) return 1.0;
  float d = abs(dot(grad / len, to_eye));
  return (1.0 - k) + k * (d + 0.5 * tf_pow(d, c.emission.w));
#endif
}

// How the ray casters (raycast.frag.glsl, brick_raycast.frag.glsl) read a pass's transfer
// functions. ONE_CHANNEL (one channel per pass: composite and layered layers, one-channel data):
// its transfer function is read from the uniform block once per ray, not at every sample
// (llvmpipe does not hoist the loads), and the channel loops have a constant trip count of 1, so
// they compile to straight code. CAST_COUNT names the includer's u_channel_count.
#ifdef ONE_CHANNEL
ChannelTf g_channel_tf;
#define CHANNEL_TF(c) g_channel_tf
#define CAST_COUNT 1
#else
#define CHANNEL_TF(c) u_channels[c]
#define CAST_COUNT u_channel_count
#endif
