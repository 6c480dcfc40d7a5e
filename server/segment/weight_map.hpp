#pragma once
// The tone-mapping weight map of a paint stroke (SPEC §6, thesis §4.2 and Fig. 4.9): per pixel
// of the view the stroke was drawn on, the brightness of the tone-mapped rendering divided by the
// brightness of the same rendering without 2D tone mapping. Projected with the stroke, it
// multiplies the TF-adjusted value V in the seed pass and in the stopping function, so what tone
// mapping brightened seeds and grows more easily and what it darkened less, without changing the
// brush settings.
//
// Both renderings show only the painted channel, from the stroke's camera at the stroke's
// viewport size, with the scene's transfer function, render mode and pass structure (its layer,
// group and view tones as displayed) and no overlays: the weight is the brightness change tone
// mapping gives the painted data, not other channels that happen to overlap it.
//
// The scene preparation and the image ratio are plain data (unit-tested); render_weight_map runs
// on the render thread through the compute context.
#include <memory>
#include <span>

#include "core/camera.hpp"
#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/scene.hpp"
#include "segment/brush.hpp"

namespace fluocast::render {
class ComputeContext;
}

namespace fluocast::segment {

// Below this brightness (max of premultiplied r, g, b) a pixel shows nothing in the raw
// rendering (under a third of one display step): tone mapping cannot have changed what the user
// sees there, so its weight is 1.
inline constexpr float kWeightMapDarkBrightness = 1.0f / 1024.0f;

// True when some 2D tone of the passes that draw `channel` differs from the identity (its own
// tone, its group's, the view's). False means every weight would be 1: no map is needed.
bool tone_mapping_active(const core::Scene& scene, int channel);

// The scene of the tone-mapped rendering: view 0 of `displayed` alone, seen through `camera`,
// with only `channel` visible and no overlays (shading, shadow, background).
core::Scene weight_map_scene(const core::Scene& displayed, int channel, const core::Camera& camera);

// The same scene with every 2D tone (channel, group, view) set to the identity.
core::Scene without_tone_mapping(const core::Scene& scene);

// Per pixel brightness(toned) / brightness(raw), brightness = max(r, g, b) of premultiplied RGBA
// floats; 1 where the raw pixel is darker than kWeightMapDarkBrightness; clamped to
// [0, kMaxWeight]. Inputs: width x height RGBA, rows bottom-up (GL order); the map has row 0 at
// the top (the viewport's order, brush.hpp).
WeightMap weight_map_from_images(std::span<const float> toned_rgba, std::span<const float> raw_rgba, int width,
                                 int height);

// Renders both images on the render thread and returns the map (viewport-sized). Errors when the
// scene cannot be drawn (bad sizes, channel out of range).
core::Result<WeightMap> render_weight_map(render::ComputeContext& ctx,
                                          const std::shared_ptr<const core::Timepoint>& timepoint,
                                          const core::Scene& displayed, int channel, const core::Camera& camera,
                                          Viewport viewport);

}  // namespace fluocast::segment
