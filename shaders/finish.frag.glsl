// Float image -> displayable RGBA8: composite the premultiplied volume image over the background
// and clamp (the unorm conversion rounds to nearest). 2D passes on the float image go before this.
layout(location = 0) out vec4 o_color;

uniform sampler2D u_image;
uniform vec3 u_background;

void main() {
  vec4 c = texelFetch(u_image, ivec2(gl_FragCoord.xy), 0);
  vec3 rgb = c.rgb + (1.0 - clamp(c.a, 0.0, 1.0)) * u_background;
  o_color = vec4(clamp(rgb, 0.0, 1.0), 1.0);
}
