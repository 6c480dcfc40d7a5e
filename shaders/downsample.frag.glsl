// One low-pass pyramid level: the 2x2 box mean of the level below (sizes halve, rounded down).
layout(location = 0) out vec4 o_color;

uniform sampler2D u_source;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy) * 2;
  o_color = 0.25 * (texelFetch(u_source, p, 0) + texelFetch(u_source, p + ivec2(1, 0), 0) +
                    texelFetch(u_source, p + ivec2(0, 1), 0) + texelFetch(u_source, p + ivec2(1, 1), 0));
}
