// View image -> displayable RGBA8: the view-level 2D pass (image2d.glsl), the SPEC §4 overlays
// (brightness only), then the premultiplied image over the background, clamped (the unorm
// conversion rounds to nearest).
// Overlays read the overlay pass image u_aux = (sum w shade, sum w, sum w depth) with w the
// front-to-back opacity weights of a DVR pass: shading overlay (MIP) multiplies by
// mix(1, mean shade, strength); the shadow overlay compares the pixel's mean depth with the mean
// depth of a blurred neighbourhood toward the light (pyramid level SHADOW_LEVEL of u_aux, offset by
// u_shadow_offset) and darkens by strength * clamp(depth difference * SHADOW_GAIN, 0, 1).
// OVERLAYS: the variant with overlays (without it their code is left out, see image2d.glsl).
#include "image2d.glsl"

layout(location = 0) out vec4 o_color;

uniform vec3 u_background;
#ifdef OVERLAYS
uniform sampler2D u_aux;
uniform sampler2D u_aux_blur;
uniform float u_shading_overlay;
uniform float u_shadow_overlay;
uniform vec2 u_shadow_offset;  // texture coordinates toward the light

const float kShadowGain = 20.0;
const float kMinWeight = 1e-4;
#endif

void main() {
  vec4 c = toned_pixel();
  float k = 1.0;
#ifdef OVERLAYS
  if (u_shading_overlay > 0.0 || u_shadow_overlay > 0.0) {
    vec4 aux = texelFetch(u_aux, ivec2(gl_FragCoord.xy), 0);
    if (aux.y > kMinWeight) {
      if (u_shading_overlay > 0.0) k *= mix(1.0, aux.x / aux.y, u_shading_overlay);
      if (u_shadow_overlay > 0.0) {
        vec4 b = texture(u_aux_blur, gl_FragCoord.xy / u_size + u_shadow_offset);
        if (b.y > kMinWeight) k *= 1.0 - u_shadow_overlay * clamp((aux.z / aux.y - b.z / b.y) * kShadowGain, 0.0, 1.0);
      }
    }
  }
#endif
  vec3 rgb = c.rgb * k + (1.0 - clamp(c.a, 0.0, 1.0)) * u_background;
  o_color = vec4(clamp(rgb, 0.0, 1.0), 1.0);
}
