// SPEC §4 2D passes on a float image, shared by compose.frag.glsl and finish.frag.glsl: scale-space
// equalization over a low-pass pyramid, then gamma and luminance (tone.glsl), in one pass.
// Equalization (blend t): c_eq = sum_i w_i c / (mean_i + floor) over pyramid levels 1..5 (2x2 box
// means, sampled bilinearly at the pixel), e = (1 - t) c + t c_eq, then the Reinhard-style
// compression e / (e + 1) blended by t. Premultiplied colour; alpha is untouched.
// Mirrored in tests/reference/render/. EQUALIZE: the variant for t > 0 (render/image_passes.hpp);
// without it the equalization code is left out, not just skipped: llvmpipe runs both sides of a
// branch, so its five texture lookups cost every pixel of every frame.
#include "tone.glsl"

uniform sampler2D u_image;
uniform vec3 u_tone;            // 1/gamma, f(L), equalization blend t
uniform vec2 u_size;            // u_image size in pixels
#ifdef EQUALIZE
uniform sampler2D u_levels[5];  // pyramid levels 1..5 of u_image

const float kEqualizeWeights[5] = float[5](0.43, 0.26, 0.17, 0.10, 0.04);
const float kEqualizeFloor = 1.0 / 255.0;  // guards c / mean where the neighbourhood is empty
#endif

// The 2D pass on pixel value c of u_image at this fragment (compose.frag.glsl may colour-map it first).
vec4 toned(vec4 c) {
  vec3 rgb = c.rgb;
#ifdef EQUALIZE
  float t = u_tone.z;
  if (t > 0.0) {
    vec2 uv = gl_FragCoord.xy / u_size;
    vec3 eq = vec3(0.0);
    for (int i = 0; i < 5; ++i) eq += kEqualizeWeights[i] * rgb / (texture(u_levels[i], uv).rgb + kEqualizeFloor);
    vec3 e = mix(rgb, eq, t);
    rgb = mix(e, e / (e + 1.0), t);
  }
#endif
  return vec4(tone_map(rgb, u_tone.x, u_tone.y), c.a);
}

vec4 toned_pixel() { return toned(texelFetch(u_image, ivec2(gl_FragCoord.xy), 0)); }
