// SPEC §4 colour-mapped MIP: the MIP value v in [0,1] through a colormap in 2D, so colour keeps an
// exact intensity meaning. Ids follow core::Colormap (0 none). Mirrored in tests/reference/render/.
vec3 colormap(int id, float v) {
  v = clamp(v, 0.0, 1.0);
  if (id == 1) {  // rainbow: blue, cyan, green, yellow, red at 0, 1/4, 1/2, 3/4, 1
    float x = v * 4.0;
    return clamp(vec3(x - 2.0, x < 2.0 ? x : 4.0 - x, 2.0 - x), 0.0, 1.0);
  }
  if (id == 2) return clamp(vec3(3.0 * v, 3.0 * v - 1.0, 3.0 * v - 2.0), 0.0, 1.0);  // hot
  if (id == 3) return vec3(v, 1.0 - v, 1.0);                                          // cool
  if (id == 4) {  // diverging: blue, white, red
    return v < 0.5 ? vec3(2.0 * v, 2.0 * v, 1.0) : vec3(1.0, 2.0 - 2.0 * v, 2.0 - 2.0 * v);
  }
  return vec3(v);  // monochrome
}
