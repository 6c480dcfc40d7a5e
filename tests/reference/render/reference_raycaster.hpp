#pragma once
// CPU twin of shaders/raycast.frag.glsl + finish.frag.glsl in double precision: the same optical
// model (SPEC §2 transfer function, depth-mode multichannel DVR front to back with early
// termination, MIP of t), the same sampling positions and GL-style trilinear filtering with
// clamp-to-edge, written independently of server/render/ so the GL tests compare two
// implementations. Slow by design: use small volumes and images.
#include <cstdint>
#include <vector>

#include <glm/vec4.hpp>

#include "core/dataset.hpp"
#include "core/scene.hpp"

namespace fluocast::reference {

struct ReferenceImage {
  int width = 0;
  int height = 0;
  std::vector<glm::dvec4> premultiplied;  // volume pass output, rows bottom-up (GL order)
  std::vector<glm::dvec4> toned;          // view image after the view-level 2D tone, before the finish pass
  std::vector<std::uint8_t> rgba;         // finish pass: over the background, clamped, rounded
};

// Per timepoint channel: its selection mask (u8, u = value / 255, the channel's dims) or null.
// Selected voxels take the channel's complementary hue in proportion to u (SPEC §6).
struct ReferenceOverlays {
  std::vector<const core::Volume*> selection_masks;
};

// Renders `scene` of `timepoint` at width x height. Preconditions (checked by the caller's test):
// a valid scene with one ChannelParams per channel, channels of equal dims and spacing.
ReferenceImage render_reference(const core::Timepoint& timepoint, const core::Scene& scene, int width, int height,
                                const ReferenceOverlays* overlays = nullptr);

// FluoRender's selection colour: the hue opposite the channel colour's, fully saturated and bright
// (a grey channel, hue 0, gets cyan). Written independently of render/'s version.
glm::dvec3 reference_selection_tint(glm::dvec3 channel_color);

// Trilinear sample of the normalized stored value at texture coordinate tc (GL conventions).
double sample_trilinear(const core::Volume& volume, glm::dvec3 tc);

// The SPEC §2 functions of shaders/transfer_function.glsl, in double precision.
struct TfChannel {
  glm::dvec3 color{1.0};
  double scale = 1.0;
  core::ChannelParams params;
  bool boundary = false;
};
double tf_scaled(const TfChannel& c, double stored);
double tf_value(const TfChannel& c, double x, double gradient_magnitude);
double tf_alpha(const TfChannel& c, double t, double step_ratio);
double tf_shade(const TfChannel& c, glm::dvec3 gradient, glm::dvec3 to_eye);

// SPEC §4 colormaps of shaders/colormap.glsl.
glm::dvec3 reference_colormap(core::Colormap map, double v);

// Image comparison figures on RGB (alpha ignored), 8-bit units.
struct ImageDiff {
  double mean_abs = 0.0;
  double max_abs = 0.0;
  double psnr_db = 0.0;      // +inf when identical
  double fraction_over = 0.0;  // fraction of channel values differing by more than `threshold`
};
ImageDiff compare_rgba8(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b, int threshold = 8);

}  // namespace fluocast::reference
