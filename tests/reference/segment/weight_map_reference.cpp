#include "reference/segment/weight_map_reference.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "reference/render/reference_raycaster.hpp"

namespace fluocast::reference {

segment::WeightMap reference_weight_map(const core::Timepoint& timepoint, const core::Scene& displayed, int channel,
                                        const core::Camera& camera, segment::Viewport viewport) {
  core::Scene toned = displayed;
  toned.layout = core::ViewLayout::kSingle;
  toned.extra_views.clear();
  toned.view.camera = camera;
  toned.view.shading_overlay = 0.0f;
  toned.view.shadow_overlay = 0.0f;
  for (std::size_t c = 0; c < toned.channels.size(); ++c) toned.channels[c].visible = static_cast<int>(c) == channel;
  core::Scene raw = toned;
  raw.view.tone = core::ToneParams{};
  for (auto& c : raw.channels) c.tone = core::ToneParams{};
  for (auto& g : raw.groups) g.tone = core::ToneParams{};

  const int w = viewport.width;
  const int h = viewport.height;
  const ReferenceImage a = render_reference(timepoint, toned, w, h);
  const ReferenceImage b = render_reference(timepoint, raw, w, h);
  segment::WeightMap map{w, h, std::vector<float>(static_cast<std::size_t>(w) * h, 1.0f)};
  auto bright = [](const glm::dvec4& c) { return std::max({c.r, c.g, c.b}); };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t gl_pixel = static_cast<std::size_t>(h - 1 - y) * w + x;  // bottom-up
      const double under = bright(b.toned[gl_pixel]);
      if (under < 1.0 / 1024.0) continue;
      map.weights[static_cast<std::size_t>(y) * w + x] =
          static_cast<float>(std::clamp(bright(a.toned[gl_pixel]) / under, 0.0, 64.0));
    }
  }
  return map;
}

}  // namespace fluocast::reference
