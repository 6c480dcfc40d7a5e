#include "segment/weight_map.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "render/compute.hpp"

namespace fluocast::segment {

namespace {

bool identity(const core::ToneParams& tone) { return tone == core::ToneParams{}; }

float brightness(std::span<const float> rgba, std::size_t pixel) {
  const std::size_t i = pixel * 4u;
  return std::max({rgba[i], rgba[i + 1], rgba[i + 2]});
}

}  // namespace

bool tone_mapping_active(const core::Scene& scene, int channel) {
  if (!identity(scene.view.tone)) return true;
  if (channel >= 0 && static_cast<std::size_t>(channel) < scene.channels.size() &&
      !identity(scene.channels[static_cast<std::size_t>(channel)].tone)) {
    return true;
  }
  const core::ChannelGroup* group = core::group_of(scene.groups, channel);
  return group != nullptr && !identity(group->tone);
}

core::Scene weight_map_scene(const core::Scene& displayed, int channel, const core::Camera& camera) {
  core::Scene scene = displayed;
  scene.layout = core::ViewLayout::kSingle;
  scene.extra_views.clear();
  scene.camera_sync = false;
  scene.view.camera = camera;
  // Overlays and the background only enter the finish pass, which the weight map does not read;
  // cleared anyway so the set-up cannot ask for the overlay pass.
  scene.view.shading_overlay = 0.0f;
  scene.view.shadow_overlay = 0.0f;
  scene.view.background = glm::vec3(0.0f);
  for (std::size_t c = 0; c < scene.channels.size(); ++c) {
    scene.channels[c].visible = static_cast<int>(c) == channel;
  }
  return scene;
}

core::Scene without_tone_mapping(const core::Scene& scene) {
  core::Scene out = scene;
  out.view.tone = {};
  for (auto& c : out.channels) c.tone = {};
  for (auto& g : out.groups) g.tone = {};
  return out;
}

WeightMap weight_map_from_images(std::span<const float> toned_rgba, std::span<const float> raw_rgba, int width,
                                 int height) {
  WeightMap map;
  map.width = width;
  map.height = height;
  const std::size_t w = static_cast<std::size_t>(std::max(width, 0));
  const std::size_t h = static_cast<std::size_t>(std::max(height, 0));
  map.weights.assign(w * h, 1.0f);
  if (toned_rgba.size() < w * h * 4u || raw_rgba.size() < w * h * 4u) return map;
  for (std::size_t y = 0; y < h; ++y) {
    const std::size_t source_row = h - 1 - y;  // bottom-up in, top-down out
    for (std::size_t x = 0; x < w; ++x) {
      const std::size_t pixel = source_row * w + x;
      const float raw = brightness(raw_rgba, pixel);
      if (!(raw >= kWeightMapDarkBrightness)) continue;  // also catches NaN
      const float ratio = brightness(toned_rgba, pixel) / raw;
      map.weights[y * w + x] = std::isfinite(ratio) ? std::clamp(ratio, 0.0f, static_cast<float>(kMaxWeight)) : 1.0f;
    }
  }
  return map;
}

core::Result<WeightMap> render_weight_map(render::ComputeContext& ctx,
                                          const std::shared_ptr<const core::Timepoint>& timepoint,
                                          const core::Scene& displayed, int channel, const core::Camera& camera,
                                          Viewport viewport) {
  if (channel < 0 || static_cast<std::size_t>(channel) >= displayed.channels.size()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "no such channel");
  }
  const core::Scene toned = weight_map_scene(displayed, channel, camera);
  std::vector<float> toned_rgba;
  if (auto s = ctx.render_view_image(timepoint, toned, viewport.width, viewport.height, toned_rgba); !s) {
    return s.error();
  }
  std::vector<float> raw_rgba;
  if (auto s = ctx.render_view_image(timepoint, without_tone_mapping(toned), viewport.width, viewport.height, raw_rgba);
      !s) {
    return s.error();
  }
  return weight_map_from_images(toned_rgba, raw_rgba, viewport.width, viewport.height);
}

}  // namespace fluocast::segment
