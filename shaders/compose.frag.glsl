// One 2D pass of a layer or group image (equalization, gamma, luminance) written into its
// parent's image; the GL blender combines it there: added (composite) or "over" (layered, later
// on top). Alpha always combines as "over".
// Colour-mapped MIP (SPEC §4): the layer image holds the MIP value v (in .r) and the colormap is
// applied here, in 2D, so changing the colormap reruns only the 2D passes on the cached image.
#include "image2d.glsl"
#include "colormap.glsl"

layout(location = 0) out vec4 o_color;

// 0: the image holds colour; else it holds (MIP value v, 1 where the ray met the box, 0, alpha) and
// gets the colormap of v (rays that missed the box stay empty).
uniform int u_colormap;

void main() {
  vec4 c = texelFetch(u_image, ivec2(gl_FragCoord.xy), 0);
  if (u_colormap != 0) c = c.g > 0.5 ? vec4(colormap(u_colormap, c.r), c.a) : vec4(0.0);
  o_color = toned(c);
}
