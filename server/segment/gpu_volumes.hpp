#pragma once
// GPU-resident volumes of the segment engine: the channel being painted on (read only) and the
// selection mask (R8, 0..255 = u in [0,1], FluoRender's mask format). Created, used and destroyed
// on the GL thread only; other modules see plain data (core::Volume copies).
#include <cstdint>
#include <optional>
#include <vector>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "gpu/gl_objects.hpp"
#include "segment/mask_stats.hpp"
#include "segment/view_projection.hpp"

namespace fluocast::segment {

class StrokeJob;

// The channel volume as a 3D texture (R8 / R16 unorm / R32F), sampled with texelFetch.
class ChannelTexture {
 public:
  ChannelTexture() = default;
  // Uploads the voxels; intensity scale per SPEC §1 taken from the volume (compute_range() first).
  static core::Result<ChannelTexture> upload(const core::Volume& volume);
  // Uploads `box` (a sub-box of a dataset channel) placed by `frame` (dims = box dims, offset and
  // dataset dims set), with the whole channel's intensity scale.
  static core::Result<ChannelTexture> upload(const core::Volume& box, const VolumeFrame& frame, double intensity_scale);
  // Uses a texture the renderer already holds (not owned; it must outlive this object's use).
  static ChannelTexture borrow(GLuint texture, const VolumeFrame& frame, double intensity_scale);

  GLuint id() const { return borrowed_ != 0 ? borrowed_ : owned_.id(); }
  const VolumeFrame& frame() const { return frame_; }
  double intensity_scale() const { return intensity_scale_; }

 private:
  gpu::Texture owned_;
  GLuint borrowed_ = 0;
  VolumeFrame frame_;
  double intensity_scale_ = 1.0;
};

// One channel's selection: the R8 texture the renderer samples plus a host mirror that is
// refreshed after every stroke (statistics, undo snapshots, persistence, export).
class MaskVolume {
 public:
  MaskVolume() = default;
  static core::Result<MaskVolume> create(const VolumeFrame& frame);

  GLuint texture_id() const { return texture_.id(); }
  const VolumeFrame& frame() const { return frame_; }
  // The host copy (u8, same dims and spacing as the channel).
  const core::Volume& host() const { return host_; }

  // Replaces the mask (undo/redo, a mask loaded from disk). Dims must match; type must be u8.
  core::Status upload(const core::Volume& mask);
  core::Status clear();
  // Reads the texture back into host() (after a stroke finishes).
  void read_back();
  // Reads only the box [lo, lo + size) back; with zero_outside the rest of host() becomes 0
  // (a replacing stroke cleared it on the GPU), otherwise it is kept (the stroke did not touch it).
  void read_back_region(glm::ivec3 lo, glm::ivec3 size, bool zero_outside);

 private:
  gpu::Texture texture_;
  VolumeFrame frame_;
  // Sums of host(), kept up to date by strokes (see StrokeJob::finish); empty when unknown.
  std::optional<MaskSums> sums_;
  bool sums_have_intensity_ = false;
  friend class StrokeJob;

  core::Volume host_;
  std::vector<std::uint8_t> staging_;  // reused by read_back_region
};

}  // namespace fluocast::segment
