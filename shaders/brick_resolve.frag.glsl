// Turns one accumulated bricked image into its contribution to the view image, as the end of
// raycast.frag.glsl does for a whole ray: DVR (u_mip 0) applies the pass's tone mapping to the
// premultiplied colour; MIP (u_mip 1) turns the maximum t of channel u_channel (in .r) into
// colour (or a colormap), then tone maps; u_label: the labelled channel's (colour, t). The GL blender adds it to the view image like the
// unbricked passes (depth: colour added and alpha max; composite; layered). A colormap colours
// only rays that meet the (clipped) box, as the unbricked layer image (ray_setup.glsl).
// u_layer_form 1 (MIP): writes what the unbricked MIP layer image holds, without a tone: colour,
// or with a colormap (t, 1, 0, t > 0) on the box, so a layer that needs its whole image (a tone
// over several channels, equalization) takes the unbricked 2D pass (compose.frag.glsl) on it.
#include "ray_setup.glsl"
#include "transfer_function.glsl"
#include "tone.glsl"
#include "colormap.glsl"

layout(location = 0) out vec4 o_color;

uniform sampler2D u_image;
uniform int u_mip;
uniform int u_channel;
uniform int u_colormap;
uniform vec2 u_layer_tone;
uniform int u_tinted;  // MIP with a selection: .g holds max(t·u), drawn in u_tint (SPEC §6)
uniform vec3 u_tint;
uniform int u_label;  // MIP of the labelled channel: (label colour x shade, t) from the depth-tested pass
uniform int u_layer_form;

void main() {
  vec4 c = texelFetch(u_image, ivec2(gl_FragCoord.xy), 0);
  vec4 acc = c;
  if (u_mip != 0) {
    float t = c.r;
    ChannelTf ch = u_channels[u_channel];
    if (u_label != 0) {
      acc = vec4(c.rgb * (ch.emission.x * ch.emission.y * c.a), ch.emission.y * c.a);
    } else if (u_colormap != 0) {
      vec3 origin;
      vec3 dir;
      make_ray(gl_FragCoord.xy, origin, dir);
      float t_near;
      float t_far;
      if (!intersect_box(origin, dir, t_near, t_far)) {
        acc = vec4(0.0);
      } else if (u_layer_form != 0) {
        acc = vec4(t, 1.0, 0.0, t > 0.0 ? 1.0 : 0.0);
      } else {
        acc = vec4(colormap(u_colormap, t), t > 0.0 ? 1.0 : 0.0);
      }
    } else {
      if (u_tinted != 0) {
        float sel = c.g;
        acc = vec4((ch.color_scale.rgb * (t - sel) + u_tint * sel) * (ch.emission.x * ch.emission.y), ch.emission.y * t);
      } else {
        acc = vec4(ch.color_scale.rgb * (ch.emission.x * ch.emission.y * t), ch.emission.y * t);
      }
    }
  }
  if (u_layer_form == 0) acc.rgb = tone_map(acc.rgb, u_layer_tone.x, u_layer_tone.y);
  o_color = acc;
}
