// 2D passes and their skips (issue #4 p.4 and p.7): each SPEC §4 effect changes the image; a
// 2D-only change reruns only the 2D passes on cached layer images; in composite/layered mode only
// changed layers are re-cast; every skipped frame equals a frame rendered from scratch.
#include <cstdlib>

#include "core/scene.hpp"
#include "gl_test_support.hpp"
#include "reference/render/reference_raycaster.hpp"

namespace fluocast::render {
namespace {

using testing::CapturedLog;
using testing::render_sync;

class PassesGl : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    log_ = std::make_shared<CapturedLog>();
    thread_ = testing::start_thread(log_);
    dataset_ = testing::small_demo();
    timepoint_ = dataset_->timepoint(0).value();
  }
  static void TearDownTestSuite() {
    thread_.reset();
    timepoint_.reset();
    dataset_.reset();
    log_.reset();
  }
  static core::Scene scene() {
    core::Scene s = make_default_scene(dataset_->info(), 1.0);
    core::orbit(s.view.camera, 0.4, 0.5);
    return s;
  }
  static std::vector<std::uint8_t> draw(const core::Scene& s, std::uint64_t key) {
    auto image = render_sync(*thread_, timepoint_, s, kSize, kSize, key);
    EXPECT_TRUE(image.ok()) << (image.ok() ? "" : image.error().message);
    return image.ok() ? image.value()->rgba : std::vector<std::uint8_t>{};
  }
  // A frame drawn with no cached layers: a key used only once.
  static std::vector<std::uint8_t> fresh(const core::Scene& s) { return draw(s, next_fresh_key_++); }
  static double mean_abs(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
    return reference::compare_rgba8(a, b).mean_abs;
  }
  static constexpr int kSize = 40;
  static inline std::shared_ptr<CapturedLog> log_;
  static inline std::unique_ptr<RenderThread> thread_;
  static inline std::shared_ptr<core::Dataset> dataset_;
  static inline std::shared_ptr<const core::Timepoint> timepoint_;
  static inline std::uint64_t next_fresh_key_ = 1000;
};

TEST_F(PassesGl, EachTwoDimensionalEffectChangesTheImage) {
  ASSERT_NE(thread_, nullptr);
  core::Scene base = scene();
  base.view.channel_mix = core::ChannelMix::kComposite;
  const auto plain = fresh(base);
  const auto changed = [&](auto tweak) {
    core::Scene s = base;
    tweak(s);
    return mean_abs(plain, fresh(s));
  };
  EXPECT_GT(changed([](core::Scene& s) { s.view.tone.equalization = 1.0f; }), 1.0) << "view equalization";
  EXPECT_GT(changed([](core::Scene& s) { s.channels[1].tone.equalization = 1.0f; }), 0.5) << "channel equalization";
  EXPECT_GT(changed([](core::Scene& s) {
              s.groups.push_back({.name = "g", .channels = {0, 1}, .tone = {.gamma = 2.0f, .luminance = 1.5f}});
            }),
            1.0)
      << "group tone";
  EXPECT_GT(changed([](core::Scene& s) { s.view.shadow_overlay = 1.0f; }), 0.2) << "shadow overlay";
  EXPECT_GT(changed([](core::Scene& s) {
              s.view.mode = core::RenderMode::kMip;
              s.view.shading_overlay = 1.0f;
            }),
            1.0)
      << "shading overlay (vs DVR, so compare MIP below)";
  core::Scene mip = base;
  mip.view.mode = core::RenderMode::kMip;
  const auto mip_plain = fresh(mip);
  mip.view.shading_overlay = 1.0f;
  EXPECT_GT(mean_abs(mip_plain, fresh(mip)), 1.0) << "MIP shading overlay";
  mip.view.shading_overlay = 0.0f;
  mip.view.colormap = core::Colormap::kHot;
  const auto hot = fresh(mip);
  mip.view.shadow_overlay = 1.0f;
  const auto hot_shadow = fresh(mip);
  EXPECT_GT(mean_abs(hot, hot_shadow), 0.2) << "MIP shadow overlay";
  // Overlays modulate brightness only: where the colormapped pixel is lit, the shadowed one keeps its hue
  // order (red >= green >= blue in the hot map).
  for (std::size_t p = 0; p < hot_shadow.size() / 4; ++p) {
    ASSERT_GE(hot_shadow[p * 4] + 1, hot_shadow[p * 4 + 1]) << p;
    ASSERT_GE(hot_shadow[p * 4 + 1] + 1, hot_shadow[p * 4 + 2]) << p;
  }
  EXPECT_FALSE(log_->contains("GL error"));
}

TEST_F(PassesGl, TwoDimensionalChangesRerunOnlyTheTwoDimensionalPasses) {
  ASSERT_NE(thread_, nullptr);
  const std::uint64_t key = 1;
  core::Scene s = scene();
  draw(s, key);
  const RenderStats before = thread_->stats();
  int frame = 0;
  for (auto tweak : std::vector<std::function<void(core::Scene&)>>{
           [](core::Scene& t) { t.view.tone = {.gamma = 1.8f, .luminance = 1.4f}; },
           [](core::Scene& t) { t.view.tone.equalization = 0.7f; },
           [](core::Scene& t) { t.view.background = {0.2f, 0.1f, 0.0f}; },
       }) {
    tweak(s);
    s.revision = static_cast<std::uint64_t>(++frame);
    const auto skipped = draw(s, key);
    EXPECT_EQ(skipped, fresh(s)) << "frame " << frame << " differs from an unskipped render";
  }
  const RenderStats after = thread_->stats();
  // Three frames with one cached layer each, plus three fresh frames that each cast one layer.
  EXPECT_EQ(after.frames_2d_only - before.frames_2d_only, 3u);
  EXPECT_EQ(after.layers_reused - before.layers_reused, 3u);
  EXPECT_EQ(after.layers_cast - before.layers_cast, 3u) << "only the three fresh frames cast";
  // With depth cueing the background is part of the cast.
  s.view.depth_cue = 0.5f;
  s.revision = 10;
  draw(s, key);
  const RenderStats cued = thread_->stats();
  s.view.background = {0.0f, 0.3f, 0.0f};
  s.revision = 11;
  EXPECT_EQ(draw(s, key), fresh(s));
  EXPECT_EQ(thread_->stats().frames_2d_only, cued.frames_2d_only);
  EXPECT_GT(after.layer_cache_bytes, 0u);
}

TEST_F(PassesGl, OnlyChangedLayersAreRecastInCompositeAndLayeredModes) {
  ASSERT_NE(thread_, nullptr);
  for (auto mix : {core::ChannelMix::kComposite, core::ChannelMix::kLayered}) {
    const std::uint64_t key = mix == core::ChannelMix::kComposite ? 2 : 3;
    core::Scene s = scene();
    s.view.channel_mix = mix;
    draw(s, key);
    RenderStats before = thread_->stats();
    s.channels[1].low_threshold = 0.2f;
    s.revision = 2;
    const auto partial = draw(s, key);
    RenderStats after = thread_->stats();
    EXPECT_EQ(after.layers_cast - before.layers_cast, 1u) << "only channel 1 is re-cast";
    EXPECT_EQ(after.layers_reused - before.layers_reused, 2u);
    EXPECT_EQ(partial, fresh(s));
    // A channel's 2D tone re-casts nothing.
    before = thread_->stats();
    s.channels[2].tone = {.gamma = 0.6f, .luminance = 1.3f, .equalization = 0.4f};
    s.revision = 3;
    const auto toned = draw(s, key);
    after = thread_->stats();
    EXPECT_EQ(after.layers_cast - before.layers_cast, 0u);
    EXPECT_EQ(after.frames_2d_only - before.frames_2d_only, 1u);
    EXPECT_EQ(toned, fresh(s));
    // Overlays: the overlay pass is cast once, then a strength change is 2D-only.
    s.view.shadow_overlay = 0.5f;
    s.revision = 4;
    draw(s, key);
    before = thread_->stats();
    s.view.shadow_overlay = 0.9f;
    s.revision = 5;
    const auto shadowed = draw(s, key);
    after = thread_->stats();
    EXPECT_EQ(after.layers_cast - before.layers_cast, 0u);
    EXPECT_EQ(shadowed, fresh(s));
  }
}

TEST_F(PassesGl, AColormapChangeRerunsOnlyTheTwoDimensionalPasses) {
  ASSERT_NE(thread_, nullptr);
  const std::uint64_t key = 5;
  core::Scene s = scene();
  s.view.mode = core::RenderMode::kMip;
  s.view.colormap = core::Colormap::kHot;
  const auto hot = draw(s, key);
  std::uint64_t revision = 1;
  for (auto map : {core::Colormap::kRainbow, core::Colormap::kCool, core::Colormap::kDiverging,
                   core::Colormap::kMonochrome, core::Colormap::kHot}) {
    const RenderStats before = thread_->stats();
    s.view.colormap = map;
    s.revision = ++revision;
    const auto skipped = draw(s, key);
    const RenderStats after = thread_->stats();
    EXPECT_EQ(after.layers_cast - before.layers_cast, 0u) << "colormap " << static_cast<int>(map);
    EXPECT_EQ(after.layers_reused - before.layers_reused, 1u);
    EXPECT_EQ(after.frames_2d_only - before.frames_2d_only, 1u);
    EXPECT_EQ(skipped, fresh(s)) << "colormap " << static_cast<int>(map) << " differs from an unskipped render";
  }
  EXPECT_EQ(draw(s, key), hot) << "back to the first colormap";
  // Colour-mapped and plain MIP cast different layer images: switching the colormap off re-casts.
  const RenderStats before = thread_->stats();
  s.view.colormap = core::Colormap::kNone;
  s.revision = ++revision;
  const auto plain = draw(s, key);
  EXPECT_EQ(thread_->stats().layers_cast - before.layers_cast, 1u);
  EXPECT_EQ(plain, fresh(s));
  EXPECT_FALSE(log_->contains("GL error"));
}

TEST_F(PassesGl, ANewTimepointOrCameraRecastsEverything) {
  ASSERT_NE(thread_, nullptr);
  const std::uint64_t key = 4;
  core::Scene s = scene();
  s.view.channel_mix = core::ChannelMix::kComposite;
  draw(s, key);
  RenderStats before = thread_->stats();
  core::orbit(s.view.camera, 0.1, 0.0);
  s.revision = 2;
  draw(s, key);
  RenderStats after = thread_->stats();
  EXPECT_EQ(after.layers_cast - before.layers_cast, 3u);
  EXPECT_EQ(after.layers_reused - before.layers_reused, 0u);
  // Same scene, another timepoint object with the same voxels: cached images are not trusted.
  auto other = std::make_shared<core::Timepoint>(*timepoint_);
  before = thread_->stats();
  s.revision = 3;
  auto image = render_sync(*thread_, other, s, kSize, kSize, key);
  ASSERT_TRUE(image.ok());
  after = thread_->stats();
  EXPECT_EQ(after.layers_cast - before.layers_cast, 3u);
}

TEST(LayerCacheBound, AZeroBudgetKeepsOnlyTheLatestFrameAndStaysCorrect) {
  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions options;
  options.layer_cache_mb = 0;
  auto thread = testing::start_thread(log, options);
  ASSERT_NE(thread, nullptr);
  auto dataset = testing::small_demo();
  auto tp = dataset->timepoint(0).value();
  core::Scene s = make_default_scene(dataset->info(), 1.0);
  s.view.channel_mix = core::ChannelMix::kLayered;
  const int size = 24;
  std::vector<std::uint8_t> first;
  for (std::uint64_t key = 1; key <= 3; ++key) {
    auto image = render_sync(*thread, tp, s, size, size, key);
    ASSERT_TRUE(image.ok());
    if (key == 1) first = image.value()->rgba;
    EXPECT_EQ(image.value()->rgba, first);
    // Three layer images of this frame at most; the other keys' images are dropped.
    EXPECT_LE(thread->stats().layer_cache_bytes, 3u * size * size * 16u);
  }
}

}  // namespace
}  // namespace fluocast::render
