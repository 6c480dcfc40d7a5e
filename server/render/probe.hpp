#pragma once
// The value probe: what lies under one pixel of the rendered view, computed on the CPU from the
// host volumes with the renderer's own frame set-up (camera rays, box and clip slabs, sample
// positions, SPEC §2 transfer function in float as in shaders/transfer_function.glsl). No GL.
//   DVR: the first sample along the ray where some cast channel is visible (t > 0); every
//        channel's value is read at that position.
//   MIP: per cast channel its maximum-t sample (what the MIP pixel shows); hidden channels are
//        read at the first cast channel's maximum.
#include <vector>

#include <glm/vec3.hpp>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/scene.hpp"
#include "render/frame_setup.hpp"

namespace fluocast::render {

struct ProbeChannel {
  bool cast = false;        // visible and not fully transparent in this view
  bool hit = false;         // DVR: t > 0 at the probed sample; MIP: maximum t > 0
  float x = 0.0f;           // transfer-function input at the sample (scaled, clamped)
  float t = 0.0f;           // transfer-function output there
  double raw = 0.0;         // stored value there in data units (trilinear, like the GPU sees it)
  glm::vec3 position{0.0f};  // world µm of the sample
};

struct ProbeOutcome {
  bool hit = false;
  glm::vec3 position{0.0f};  // world µm (box centred at the origin)
  glm::ivec3 voxel{0};       // voxel indices of `position` (clamped into the volume)
  std::vector<ProbeChannel> channels;  // one per timepoint channel
};

// `pixel`: continuous pixel coordinates with GL's origin (bottom-left); the centre of pixel (i, j)
// is (i + 0.5, j + 0.5).
core::Result<ProbeOutcome> probe_pixel(const core::Timepoint& timepoint, const FrameSetup& frame, glm::vec2 pixel);

// Convenience for the session: normalized viewport coordinates, (0,0) top-left, (1,1)
// bottom-right, on a width x height view of `scene`.
core::Result<ProbeOutcome> probe_view(const core::Timepoint& timepoint, const core::Scene& scene, int width, int height,
                                      double x, double y);

// The GLSL transfer function on the CPU in float (shared with the probe's tests).
float tf_value_cpu(const GpuChannelTf& tf, float x, float gradient_magnitude);
// Trilinear sample of the normalized stored value (GL texture conventions, clamp to edge).
float sample_volume(const core::Volume& volume, glm::vec3 texture_coordinate);

}  // namespace fluocast::render
