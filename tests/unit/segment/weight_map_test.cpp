// The plain parts of the tone-mapping weight map (segment/weight_map.hpp): which scenes need one,
// the scene it is rendered from, and the per-pixel ratio with its guards and row order.
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "segment/weight_map.hpp"

namespace fluocast::segment {
namespace {

core::Scene three_channels() {
  core::Scene s;
  s.channels.resize(3);
  s.groups.push_back(core::ChannelGroup{"g", {1, 2}, core::ChannelMix::kComposite, {}, 0});
  return s;
}

TEST(WeightMap, ToneMappingActiveLooksAtThePassesOfThePaintedChannel) {
  core::Scene s = three_channels();
  EXPECT_FALSE(tone_mapping_active(s, 0));
  s.channels[2].tone.gamma = 2.0f;
  EXPECT_FALSE(tone_mapping_active(s, 0));
  EXPECT_FALSE(tone_mapping_active(s, 1));
  EXPECT_TRUE(tone_mapping_active(s, 2));
  s.groups[0].tone.equalization = 0.5f;
  EXPECT_TRUE(tone_mapping_active(s, 1));  // its group's tone
  EXPECT_FALSE(tone_mapping_active(s, 0));
  s.view.tone.luminance = 0.8f;
  EXPECT_TRUE(tone_mapping_active(s, 0));  // the view tone applies to every channel
}

TEST(WeightMap, SceneShowsOnlyThePaintedChannelFromTheStrokeCamera) {
  core::Scene s = three_channels();
  s.channels[1].visible = false;
  s.layout = core::ViewLayout::kSideBySide;
  s.extra_views.resize(1);
  s.view.shadow_overlay = 0.5f;
  s.view.background = glm::vec3(0.3f);
  s.view.tone.gamma = 0.5f;
  core::Camera camera;
  camera.distance = 1234.0;
  const core::Scene w = weight_map_scene(s, 1, camera);
  EXPECT_EQ(w.layout, core::ViewLayout::kSingle);
  EXPECT_TRUE(w.extra_views.empty());
  EXPECT_FALSE(w.channels[0].visible);
  EXPECT_TRUE(w.channels[1].visible);  // painted, so drawn even when hidden in the view
  EXPECT_FALSE(w.channels[2].visible);
  EXPECT_DOUBLE_EQ(w.view.camera.distance, 1234.0);
  EXPECT_EQ(w.view.shadow_overlay, 0.0f);
  EXPECT_EQ(w.view.tone.gamma, 0.5f);  // the tone stays: it is what the map measures
  const core::Scene raw = without_tone_mapping(w);
  EXPECT_EQ(raw.view.tone, core::ToneParams{});
  for (const auto& c : raw.channels) EXPECT_EQ(c.tone, core::ToneParams{});
  for (const auto& g : raw.groups) EXPECT_EQ(g.tone, core::ToneParams{});
}

TEST(WeightMap, RatioOfMaxComponentTopRowFirstWithGuards) {
  // 2 x 2, rows bottom-up: bottom row (0.5 grey, dark), top row (green 0.4, NaN).
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<float> raw = {0.5f, 0.5f, 0.5f, 1.0f, 1e-4f, 0, 0, 1.0f,   // bottom
                                  0.0f, 0.4f, 0.1f, 1.0f, 0.3f, 0.3f, 0.3f, 1.0f};  // top
  const std::vector<float> toned = {0.25f, 0.25f, 0.25f, 1.0f, 0.5f, 0, 0, 1.0f,
                                    0.0f, 0.8f, 0.2f, 1.0f, nan, nan, nan, 1.0f};
  const WeightMap m = weight_map_from_images(toned, raw, 2, 2);
  ASSERT_EQ(m.width, 2);
  ASSERT_EQ(m.height, 2);
  ASSERT_EQ(m.weights.size(), 4u);
  EXPECT_FLOAT_EQ(m.weights[0], 2.0f);   // top left: 0.8 / 0.4
  EXPECT_FLOAT_EQ(m.weights[1], 1.0f);   // top right: NaN toned -> 1
  EXPECT_FLOAT_EQ(m.weights[2], 0.5f);   // bottom left: 0.25 / 0.5
  EXPECT_FLOAT_EQ(m.weights[3], 1.0f);   // bottom right: raw too dark -> 1
  // Huge ratios are clamped to the request limit; the map always validates.
  const std::vector<float> dim = {0.002f, 0, 0, 1};
  const std::vector<float> bright = {10.0f, 0, 0, 1};
  EXPECT_FLOAT_EQ(weight_map_from_images(bright, dim, 1, 1).weights[0], static_cast<float>(kMaxWeight));
  // Short inputs give unit weights rather than reading past the end.
  const WeightMap short_map = weight_map_from_images(dim, dim, 4, 4);
  EXPECT_EQ(short_map.weights, std::vector<float>(16, 1.0f));
}

TEST(WeightMap, RatioMapIsAValidStrokeWeightMap) {
  std::vector<float> raw(8 * 6 * 4, 0.2f);
  std::vector<float> toned(8 * 6 * 4, 0.6f);
  StrokeRequest r;
  r.points = {StrokePoint{}};
  r.viewport = {8, 6};
  r.weight_map = weight_map_from_images(toned, raw, 8, 6);
  EXPECT_TRUE(validate(r).ok());
  EXPECT_FLOAT_EQ(r.weight_map->weights[0], 3.0f);
}

}  // namespace
}  // namespace fluocast::segment
