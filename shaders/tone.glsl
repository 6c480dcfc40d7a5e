// SPEC §4 2D tone mapping on float images: gamma then the luminance factor f(L) (computed on the
// CPU: L for L <= 1, 1 / (2 - L) above). Applied to premultiplied colour; alpha is untouched.
// Mirrored in tests/reference/render/.
vec3 tone_map(vec3 c, float inv_gamma, float luminance_factor) {
  vec3 g = vec3(c.r > 0.0 ? exp2(inv_gamma * log2(c.r)) : 0.0,
                c.g > 0.0 ? exp2(inv_gamma * log2(c.g)) : 0.0,
                c.b > 0.0 ? exp2(inv_gamma * log2(c.b)) : 0.0);
  return g * luminance_factor;
}
