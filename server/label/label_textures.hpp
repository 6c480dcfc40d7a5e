#pragma once
// The GL side of showing labels (SPEC §7): a label volume as an R32UI 3D texture (compact IDs,
// nearest) and its colour lookup as an RGBA8 buffer texture indexed by ID, what the ray caster's
// LABELS variant samples (render::OverlayTextures::labels / label_colors). GL thread only: create,
// update and destroy where the context is current.
#include <cstdint>
#include <span>

#include "core/result.hpp"
#include "gpu/gl_objects.hpp"
#include "label/label_volume.hpp"
#include "label/palette.hpp"

namespace fluocast::label {

class LabelTextures {
 public:
  // `labels` holds compact IDs (0..K); `lookup` has an entry per ID (entry 0 ignored: black).
  static core::Result<LabelTextures> upload(const LabelVolume& labels, std::span<const Rgb8> lookup);
  // The colours only (ids_texture() is 0), for labels of a channel drawn in bricks: the renderer
  // uploads their IDs brick by brick from the host volume (render::ChannelOverlay::label_bricks).
  static core::Result<LabelTextures> upload_colors(const LabelVolume& labels, std::span<const Rgb8> lookup);
  // The colours only, for host IDs of `dims` kept elsewhere (render::HostLabelIds, e.g. a streamed
  // channel's components, whose IDs are compact by construction).
  static core::Result<LabelTextures> upload_colors(glm::ivec3 dims, std::span<const Rgb8> lookup);

  // Replaces the colours (same ID count), e.g. after recolouring; the IDs stay.
  core::Status set_colors(std::span<const Rgb8> lookup);

  GLuint ids_texture() const { return ids_.id(); }
  GLuint colors_texture() const { return colors_view_.id(); }
  glm::ivec3 dims() const { return dims_; }
  std::size_t color_count() const { return color_count_; }

 private:
  LabelTextures() = default;
  gpu::Texture ids_;
  gpu::Buffer colors_;
  gpu::Texture colors_view_;
  glm::ivec3 dims_{0};
  std::size_t color_count_ = 0;
};

}  // namespace fluocast::label
