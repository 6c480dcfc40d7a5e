// Pieces of the volume passes shared by raycast.frag.glsl (the whole volume) and
// brick_raycast.frag.glsl (one brick), so both compute them with the same operations. The includer
// defines channel_x(c, tc), CHANNEL_TF(c), CAST_COUNT, RAY_TEXCOORD(p) (the texture coordinate of
// a point), depth_01(p), u_step, u_channel_first and, with GRADIENTS, channel_gradient(c, tc).
// Mirrored in tests/reference/render/reference_raycaster.cpp.

#ifndef MIP_REFINE_LEVELS
#define MIP_REFINE_LEVELS 2
#endif

// MIP of the value (MIP_OF_VALUE, VolumeRenderer::mip_of_value_exact): the sampled maximum x_max,
// taken at ray parameter s_best (from t_near), underestimates the ray's by the drop over up to half
// a step. Looks again half way to each neighbour of the best sample, then a quarter step around the
// better one (MIP_REFINE_LEVELS halvings, two samples each, clamped to [s_lo, s_hi]: the piece of
// the ray this pass samples) and returns the largest x seen: every look is a real sample on the
// ray, so it never overshoots.
float mip_refine(int c, float x_max, float s_best, float s_lo, float s_hi, vec3 origin, vec3 dir, float t_near) {
  float centre = s_best;
  float h = 0.5 * u_step;
  for (int level = 0; level < MIP_REFINE_LEVELS; ++level) {
    float s0 = max(centre - h, s_lo);
    float s1 = min(centre + h, s_hi);
    float x0 = channel_x(c, RAY_TEXCOORD(origin + dir * (t_near + s0)));
    float x1 = channel_x(c, RAY_TEXCOORD(origin + dir * (t_near + s1)));
    float best = centre;
    if (x0 > x_max) {
      x_max = x0;
      best = s0;
    }
    if (x1 > x_max) {
      x_max = x1;
      best = s1;
    }
    centre = best;
    h *= 0.5;
  }
  return x_max;
}

#ifdef GRADIENTS
// The overlay pass's shading: the headlight term of tf_shade at full strength; 1 without a normal.
float headlight(vec3 grad, vec3 to_eye, float shininess) {
  float len = length(grad);
  if (!(len > 1e-6)) return 1.0;
  float d = abs(dot(grad / len, to_eye));
  return d + 0.5 * tf_pow(d, shininess);
}

// One sample at p (texture coordinate tc) of the overlay pass (SPEC §4, MODE_AUX): DVR front to
// back over the pass's channels, accumulating (sum w shade, sum w, sum w depth) in acc.xyz with w
// the opacity weights and shade the headlight term. True when the ray is opaque (terminate).
bool aux_sample(inout vec4 acc, vec3 p, vec3 tc, vec3 dir) {
  float keep = 1.0;
  float shade_sum = 0.0;
  float a_sum = 0.0;
  for (int k = 0; k < CAST_COUNT; ++k) {
    int c = u_channel_first + k;
    ChannelTf ch = CHANNEL_TF(c);
    vec3 grad = channel_gradient(c, tc);
    float t = tf_value(ch, channel_x(c, tc), length(grad));
    if (t <= 0.0) continue;
    float a = tf_alpha(ch, t, u_step_ratio) * ch.emission.y;
    shade_sum += a * headlight(grad, -dir, ch.emission.w);
    a_sum += a;
    keep *= 1.0 - a;
  }
  float a_step = 1.0 - keep;
  if (a_step > 0.0) {
    float w = (1.0 - acc.y) * a_step;
    acc.x += w * shade_sum / a_sum;
    acc.y += w;
    acc.z += w * depth_01(p);
    if (acc.y >= 0.995) return true;
  }
  return false;
}
#endif
