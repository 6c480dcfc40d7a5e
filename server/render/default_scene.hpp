#pragma once
// The scene a dataset opens with: every channel visible in its SPEC §1 colour with the SPEC §2
// defaults, DVR, and an orthographic camera framing the whole box from the top. Used by the batch
// commands, benchmarks and tests; sessions start from it too.
#include "core/dataset.hpp"
#include "core/scene.hpp"

namespace fluocast::render {

core::Scene make_default_scene(const core::DatasetInfo& info, double aspect,
                               core::StandardView view = core::StandardView::kTop,
                               core::Projection projection = core::Projection::kOrthographic);

// A data-derived low threshold per channel for new scenes: the noise floor of fluorescence data
// (most voxels are background) absorbs along long DVR rays and fogs the image at the SPEC default
// of 0. Per channel, on the scaled axis x = scale * r: background level b = median, spread
// s = 1.4826 * median |x - b| (robust sigma), low = b + 4 s (at most 0.5; 0 when that would hide
// the whole channel). Looks at up to ~2M voxels per channel (strided), so opening stays fast.
float noise_floor_threshold(const core::Volume& volume);
void apply_noise_floor_thresholds(core::Scene& scene, const core::Timepoint& timepoint);

// SPEC §5 one-slice mode: the two planes of `axis` (0 x, 1 y, 2 z) one voxel apart around voxel
// `index` (clamped to the volume), the other axes unclipped.
core::ClipParams one_slice_clip(int axis, int index, glm::ivec3 dims);
// "Align to view": the plane set takes the camera's orientation, so its z planes face the viewer.
void align_clip_to_view(core::ClipParams& clip, const core::Camera& camera);

// The dataset box in µm (dims × voxel size), centred at the origin in world space.
glm::dvec3 dataset_extent_um(const core::DatasetInfo& info);

}  // namespace fluocast::render
