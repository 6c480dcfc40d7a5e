#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/scene.hpp"

namespace fluocast::core {
namespace {

TEST(SceneValidation, DefaultsAreValid) {
  EXPECT_TRUE(validate(ChannelParams{}));
  EXPECT_TRUE(validate(ViewParams{}));
}

TEST(SceneValidation, NaNAndOutOfRangeAreRejectedWithFieldName) {
  ChannelParams p;
  p.gamma = std::numeric_limits<float>::quiet_NaN();
  auto s = validate(p);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(s.error().message.find("gamma"), std::string::npos);

  p = ChannelParams{};
  p.alpha = 1.5f;
  EXPECT_FALSE(validate(p));

  p = ChannelParams{};
  p.low_threshold = 0.8f;
  p.high_threshold = 0.2f;
  EXPECT_FALSE(validate(p));

  p = ChannelParams{};
  p.low_threshold = p.high_threshold = 0.4f;  // equal thresholds are a legal (thin) window
  EXPECT_TRUE(validate(p));
}

TEST(SceneValidation, CameraMustBeFiniteWithUnitQuaternion) {
  ViewParams v;
  v.camera.orientation = glm::dquat(2, 0, 0, 0);
  EXPECT_FALSE(validate(v));
  v = ViewParams{};
  v.camera.target.x = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(validate(v));
  v = ViewParams{};
  v.sample_distance_voxels = 0.0f;
  EXPECT_FALSE(validate(v));
  v = ViewParams{};
  v.camera.distance = -1.0;
  EXPECT_FALSE(validate(v));
}

TEST(SceneValidation, OverlaysAndEqualizationAreRangeChecked) {
  ViewParams v;
  v.shadow_overlay = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(validate(v));
  v = ViewParams{};
  v.shading_overlay = 1.5f;
  EXPECT_FALSE(validate(v));
  v = ViewParams{};
  v.tone.equalization = -0.1f;
  EXPECT_FALSE(validate(v));
  v.tone.equalization = 1.0f;
  EXPECT_TRUE(validate(v));
}

TEST(ChannelGroups, ValidationNamesTheProblem) {
  EXPECT_TRUE(validate_groups({}, 3));
  EXPECT_TRUE(validate_groups({{.name = "a", .channels = {0, 2}}, {.name = "b", .channels = {1}}}, 3));
  auto status = validate_groups({{.channels = {0, 3}}}, 3);
  ASSERT_FALSE(status);
  EXPECT_NE(status.error().message.find("does not exist"), std::string::npos);
  status = validate_groups({{.channels = {0}}, {.channels = {1, 0}}}, 3);
  ASSERT_FALSE(status);
  EXPECT_NE(status.error().message.find("more than one group"), std::string::npos);
  EXPECT_FALSE(validate_groups({{.channels = {-1}}}, 3));
  EXPECT_FALSE(validate_groups({{.mix = static_cast<ChannelMix>(7)}}, 3));
  EXPECT_FALSE(validate_groups({{.sync = 1u << 20}}, 3));
  EXPECT_FALSE(validate_groups({{.tone = {.gamma = 0.0f}}}, 3));
  EXPECT_FALSE(validate_groups(std::vector<ChannelGroup>(kMaxGroups + 1), 3));
  EXPECT_FALSE(validate_groups({{.name = std::string(65, 'x')}}, 3));
}

TEST(ChannelGroups, SyncCopiesOnlyTheChosenFieldsWithinTheGroup) {
  Scene scene;
  scene.channels.resize(4);
  scene.channels[1].color = {0, 1, 0};
  scene.groups.push_back({.name = "g", .channels = {0, 1, 2}, .sync = kSyncThreshold | kSyncGamma});
  ChannelParams p = scene.channels[0];
  p.low_threshold = 0.2f;
  p.soft_threshold = 0.05f;
  p.gamma = 2.0f;
  p.luminance = 0.5f;        // not synced
  p.color = {1, 0, 0};       // never synced
  const auto changed = apply_channel_params(scene, 0, p);
  EXPECT_EQ(changed, (std::vector<int>{0, 1, 2}));
  for (int c : {1, 2}) {
    EXPECT_EQ(scene.channels[c].low_threshold, 0.2f);
    EXPECT_EQ(scene.channels[c].soft_threshold, 0.05f);
    EXPECT_EQ(scene.channels[c].gamma, 2.0f);
    EXPECT_EQ(scene.channels[c].luminance, 1.0f);
  }
  EXPECT_EQ(scene.channels[1].color, glm::vec3(0, 1, 0));
  EXPECT_EQ(scene.channels[0].luminance, 0.5f);
  EXPECT_EQ(scene.channels[3].low_threshold, 0.0f) << "outside the group";
  // Without sync bits only the channel itself changes.
  scene.groups[0].sync = 0;
  p.gamma = 3.0f;
  EXPECT_EQ(apply_channel_params(scene, 0, p), (std::vector<int>{0}));
  EXPECT_EQ(scene.channels[1].gamma, 2.0f);
  // A synced change that would break a member's own invariant (low > high) leaves that member.
  scene.groups[0].sync = kSyncThreshold;
  scene.channels[2].high_threshold = 0.3f;
  ChannelParams q = scene.channels[2];
  q.low_threshold = 0.0f;
  apply_channel_params(scene, 2, q);
  ChannelParams high = scene.channels[0];
  high.low_threshold = 0.5f;
  high.high_threshold = 1.0f;
  apply_channel_params(scene, 0, high);
  EXPECT_EQ(scene.channels[1].low_threshold, 0.5f);
  EXPECT_EQ(scene.channels[2].high_threshold, 1.0f) << "the whole threshold window is one synced family";
}

TEST(ViewLayouts, TilesCoverTheFrameAndPointersFindTheirView) {
  for (auto layout : {ViewLayout::kSingle, ViewLayout::kSideBySide, ViewLayout::kQuad}) {
    const int w = 51;
    const int h = 33;
    std::vector<int> owner(static_cast<std::size_t>(w) * h, -1);
    for (int v = 0; v < view_count(layout); ++v) {
      const ViewTile t = view_tile(layout, v, w, h);
      for (int y = t.y; y < t.y + t.height; ++y)
        for (int x = t.x; x < t.x + t.width; ++x) {
          ASSERT_EQ(owner[static_cast<std::size_t>(y) * w + x], -1) << "tiles overlap";
          owner[static_cast<std::size_t>(y) * w + x] = v;
        }
    }
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const int v = owner[static_cast<std::size_t>(y) * w + x];
        ASSERT_GE(v, 0) << "uncovered pixel";
        // GL rows count from the bottom; pointers from the top.
        ASSERT_EQ(view_at_pixel(layout, w, h, x, h - 1 - y), v) << x << "," << y;
      }
  }
  EXPECT_EQ(view_tile(ViewLayout::kQuad, 0, 51, 33).y, 17) << "view 0 is the upper left";
}

TEST(ViewLayouts, ExtraViewsMustMatchTheLayout) {
  Scene s;
  EXPECT_TRUE(validate_views(s));
  s.layout = ViewLayout::kQuad;
  EXPECT_FALSE(validate_views(s));
  s.extra_views.resize(3);
  EXPECT_TRUE(validate_views(s));
  s.extra_views[1].sample_distance_voxels = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(validate_views(s));
  s.extra_views[1] = ViewParams{};
  view_params(s, 2).depth_cue = 0.5f;
  EXPECT_EQ(s.extra_views[1].depth_cue, 0.5f);
}

}  // namespace
}  // namespace fluocast::core
