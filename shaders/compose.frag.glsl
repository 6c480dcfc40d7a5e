// One 2D pass of a layer or group image (equalization, gamma, luminance) written into its
// parent's image; the GL blender combines it there: added (composite) or "over" (layered, later
// on top). Alpha always combines as "over".
#include "image2d.glsl"

layout(location = 0) out vec4 o_color;

void main() { o_color = toned_pixel(); }
