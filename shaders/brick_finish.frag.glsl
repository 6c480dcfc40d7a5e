// Bricked view image -> RGBA8: the view tone (1/gamma, f(L); the bricked path draws only frames
// without equalization or overlays) and the premultiplied image over the background, clamped.
#include "tone.glsl"

layout(location = 0) out vec4 o_color;

uniform sampler2D u_image;
uniform vec3 u_background;
uniform vec2 u_view_tone;

void main() {
  vec4 c = texelFetch(u_image, ivec2(gl_FragCoord.xy), 0);
  vec3 rgb = tone_map(c.rgb, u_view_tone.x, u_view_tone.y) + (1.0 - clamp(c.a, 0.0, 1.0)) * u_background;
  o_color = vec4(clamp(rgb, 0.0, 1.0), 1.0);
}
