// GPU ray caster vs its CPU twin (tests/reference/render/, double precision) on the small demo:
// MIP and DVR, orthographic and perspective, anisotropic voxels, non-default transfer functions,
// gradients (boundary, shading) and depth cueing. Bounds are on RGBA8 output in 8-bit units.
#include <cstdio>
#include <functional>
#include <set>
#include <string>

#include "gl_test_support.hpp"
#include "reference/render/reference_raycaster.hpp"

namespace fluocast::render {
namespace {

using testing::CapturedLog;
using testing::render_sync;

struct AccuracyCase {
  std::string name;
  core::RenderMode mode = core::RenderMode::kDvr;
  core::Projection projection = core::Projection::kOrthographic;
  glm::dvec3 voxel_size{0.4, 0.4, 1.2};
  double yaw = 0.0;    // orbit from the top view (radians)
  double pitch = 0.0;
  std::function<void(core::Scene&)> tweak;
  // Bounds: PSNR of the RGB image and fraction of values off by more than 8 levels.
  double min_psnr_db = 40.0;
  double max_fraction_over = 0.002;
};

class RaycastAccuracy : public ::testing::TestWithParam<AccuracyCase> {
 protected:
  static void SetUpTestSuite() {
    log_ = std::make_shared<CapturedLog>();
    thread_ = testing::start_thread(log_);
  }
  static void TearDownTestSuite() {
    thread_.reset();
    log_.reset();
  }
  static inline std::shared_ptr<CapturedLog> log_;
  static inline std::unique_ptr<RenderThread> thread_;
};

TEST_P(RaycastAccuracy, GpuMatchesTheCpuTwin) {
  ASSERT_NE(thread_, nullptr);
  const AccuracyCase& c = GetParam();
  core::DemoOptions options;
  options.dims = {40, 40, 12};
  options.voxel_size_um = c.voxel_size;
  auto dataset = core::make_demo_dataset(options);
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  const int width = 56;
  const int height = 48;
  core::Scene scene = make_default_scene(dataset->info(), double(width) / height, core::StandardView::kTop, c.projection);
  scene.view.mode = c.mode;
  if (c.yaw != 0.0 || c.pitch != 0.0) core::orbit(scene.view.camera, c.yaw, c.pitch);
  if (c.tweak) c.tweak(scene);

  auto gpu = render_sync(*thread_, tp.value(), scene, width, height);
  ASSERT_TRUE(gpu.ok()) << gpu.error().message;
  const auto cpu = reference::render_reference(*tp.value(), scene, width, height);
  const auto diff = reference::compare_rgba8(gpu.value()->rgba, cpu.rgba);
  double mean_level = 0.0;
  for (std::size_t i = 0; i < cpu.rgba.size(); ++i) {
    if (i % 4 != 3) mean_level += cpu.rgba[i];
  }
  mean_level /= cpu.rgba.size() * 0.75;
  std::printf("[accuracy] %-28s mean_abs %.3f max_abs %.0f psnr %.1f dB over8 %.4f (mean level %.1f)\n", c.name.c_str(),
              diff.mean_abs, diff.max_abs, diff.psnr_db, diff.fraction_over, mean_level);
  RecordProperty("psnr_db", std::to_string(diff.psnr_db));
  RecordProperty("mean_abs", std::to_string(diff.mean_abs));
  EXPECT_GT(mean_level, 2.0) << "the scene should not be blank (the comparison would be empty)";
  EXPECT_GE(diff.psnr_db, c.min_psnr_db);
  EXPECT_LE(diff.fraction_over, c.max_fraction_over);
  EXPECT_LE(diff.mean_abs, 0.5);
  EXPECT_EQ(thread_->stats().gl_errors, 0u);
  EXPECT_FALSE(log_->contains("GL error"));
}

std::vector<AccuracyCase> cases() {
  std::vector<AccuracyCase> v;
  v.push_back({.name = "mip_ortho_top", .mode = core::RenderMode::kMip});
  v.push_back({.name = "dvr_ortho_top"});
  v.push_back({.name = "dvr_ortho_oblique", .yaw = 0.6, .pitch = 0.9});
  v.push_back({.name = "mip_perspective_oblique", .mode = core::RenderMode::kMip,
               .projection = core::Projection::kPerspective, .yaw = -0.7, .pitch = 0.5});
  v.push_back({.name = "dvr_perspective_oblique", .projection = core::Projection::kPerspective, .yaw = 1.1, .pitch = -0.4});
  v.push_back({.name = "dvr_anisotropic_1_to_6", .voxel_size = {0.2, 0.2, 1.2}, .yaw = 0.3, .pitch = 1.2});
  v.push_back({.name = "dvr_tf_window_gamma", .yaw = 0.4, .pitch = 0.4, .tweak = [](core::Scene& s) {
                 for (auto& ch : s.channels) {
                   ch.low_threshold = 0.15f;
                   ch.high_threshold = 0.8f;
                   ch.soft_threshold = 0.1f;
                   ch.offset_low = 0.05f;
                   ch.offset_high = 0.6f;
                   ch.gamma = 1.8f;
                   ch.alpha_power = 2.0f;
                   ch.luminance = 1.5f;
                 }
                 s.channels[1].invert = true;
                 s.channels[1].alpha = 0.4f;
                 s.view.sample_distance_voxels = 0.8f;
                 s.view.background = {0.1f, 0.1f, 0.2f};
               }});
  v.push_back({.name = "dvr_shading_boundary", .yaw = 0.5, .pitch = 0.7, .tweak = [](core::Scene& s) {
                 s.channels[0].shading = true;
                 s.channels[0].shading_strength = 0.8f;
                 s.channels[1].boundary_low = 0.3f;
                 s.channels[2].boundary_high = 0.3f;
               }});
  v.push_back({.name = "mip_boundary", .mode = core::RenderMode::kMip, .tweak = [](core::Scene& s) {
                 s.channels[0].boundary_low = 0.4f;
               }});
  v.push_back({.name = "dvr_depth_cue", .yaw = 0.2, .pitch = 1.0, .tweak = [](core::Scene& s) {
                 s.view.depth_cue = 0.8f;
                 s.view.background = {0.3f, 0.3f, 0.3f};
               }});
  v.push_back({.name = "dvr_clip_axis_aligned", .yaw = 0.5, .pitch = 0.8, .tweak = [](core::Scene& s) {
                 s.view.clip.low = {0.3f, 0.0f, 0.2f};
                 s.view.clip.high = {1.0f, 0.7f, 0.6f};
               }});
  v.push_back({.name = "mip_clip_rotated_to_view", .mode = core::RenderMode::kMip, .yaw = -0.4, .pitch = 0.6,
               .tweak = [](core::Scene& s) {
                 align_clip_to_view(s.view.clip, s.view.camera);
                 s.view.clip.low = {0.1f, 0.25f, 0.4f};
                 s.view.clip.high = {0.8f, 0.9f, 0.6f};
               }});
  v.push_back({.name = "mip_one_slice", .mode = core::RenderMode::kMip, .tweak = [](core::Scene& s) {
                 s.view.clip = one_slice_clip(2, 5, {40, 40, 12});
               }});
  v.push_back({.name = "dvr_composite", .yaw = 0.3, .pitch = 0.7, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kComposite;
               }});
  v.push_back({.name = "dvr_layered_with_channel_tone", .yaw = -0.5, .pitch = 0.4, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kLayered;
                 s.channels[0].tone = {.gamma = 2.0f, .luminance = 1.6f};
                 s.channels[2].tone = {.gamma = 0.7f, .luminance = 0.8f};
                 s.view.background = {0.2f, 0.2f, 0.2f};
               }});
  v.push_back({.name = "mip_composite_perspective", .mode = core::RenderMode::kMip,
               .projection = core::Projection::kPerspective, .yaw = 0.8, .pitch = 0.3, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kComposite;
                 s.channels[1].tone = {.gamma = 1.5f, .luminance = 1.2f};
               }});
  v.push_back({.name = "mip_layered", .mode = core::RenderMode::kMip, .yaw = 0.1, .pitch = 0.2, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kLayered;
               }});
  v.push_back({.name = "dvr_view_tone_gamma_luminance", .yaw = 0.6, .pitch = 0.6, .tweak = [](core::Scene& s) {
                 s.view.tone = {.gamma = 2.2f, .luminance = 1.7f};
               }});
  v.push_back({.name = "mip_view_tone_dim", .mode = core::RenderMode::kMip, .tweak = [](core::Scene& s) {
                 s.view.tone = {.gamma = 0.6f, .luminance = 0.5f};
                 s.view.background = {0.1f, 0.0f, 0.1f};
               }});
  // SPEC §3 groups: a depth group with its own tone composited with an ungrouped channel; a
  // composite group with member and group tones stacked "over" at view level.
  v.push_back({.name = "dvr_depth_group_in_composite_view", .yaw = 0.4, .pitch = 0.5, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kComposite;
                 s.groups.push_back({.name = "a", .channels = {2, 0}, .mix = core::ChannelMix::kDepth,
                                     .tone = {.gamma = 1.6f, .luminance = 1.3f}});
               }});
  v.push_back({.name = "mip_composite_group_in_layered_view", .mode = core::RenderMode::kMip, .yaw = -0.3, .pitch = 0.6,
               .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kLayered;
                 s.channels[1].tone = {.gamma = 0.8f, .luminance = 1.2f};
                 s.groups.push_back({.name = "b", .channels = {1, 2}, .mix = core::ChannelMix::kComposite,
                                     .tone = {.gamma = 1.2f, .luminance = 0.9f}});
                 s.view.background = {0.15f, 0.1f, 0.05f};
               }});
  v.push_back({.name = "dvr_layered_group_of_all", .yaw = 0.7, .pitch = -0.2, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kComposite;
                 s.groups.push_back({.name = "all", .channels = {0, 1, 2}, .mix = core::ChannelMix::kLayered});
               }});
  // SPEC §4 scale-space equalization per channel, per group and per view.
  v.push_back({.name = "dvr_channel_equalization", .yaw = 0.2, .pitch = 0.3, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kComposite;
                 s.channels[1].tone = {.gamma = 1.0f, .luminance = 1.0f, .equalization = 0.8f};
               }});
  v.push_back({.name = "mip_group_equalization", .mode = core::RenderMode::kMip, .yaw = 0.5, .pitch = 0.5,
               .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kComposite;
                 s.groups.push_back({.name = "eq", .channels = {0, 1}, .mix = core::ChannelMix::kDepth,
                                     .tone = {.gamma = 1.0f, .luminance = 1.0f, .equalization = 0.6f}});
               }});
  v.push_back({.name = "dvr_view_equalization", .yaw = -0.6, .pitch = 0.5, .tweak = [](core::Scene& s) {
                 s.view.tone = {.gamma = 1.3f, .luminance = 1.1f, .equalization = 1.0f};
               }});
  // SPEC §4 overlays: shading for MIP, screen-space shadow.
  v.push_back({.name = "mip_shading_overlay", .mode = core::RenderMode::kMip, .yaw = 0.6, .pitch = 0.4,
               .tweak = [](core::Scene& s) { s.view.shading_overlay = 0.8f; }});
  v.push_back({.name = "dvr_shadow_overlay", .yaw = 0.3, .pitch = 0.6, .tweak = [](core::Scene& s) {
                 s.view.shadow_overlay = 0.9f;
                 s.view.shadow_direction_deg = 135.0f;
               }});
  v.push_back({.name = "mip_colormap_shading_and_shadow", .mode = core::RenderMode::kMip, .yaw = -0.4, .pitch = 0.7,
               .tweak = [](core::Scene& s) {
                 s.view.colormap = core::Colormap::kHot;
                 s.view.shading_overlay = 0.5f;
                 s.view.shadow_overlay = 0.7f;
                 s.view.shadow_direction_deg = -30.0f;
               }});
  for (auto [name, map] : {std::pair{"mip_colormap_rainbow", core::Colormap::kRainbow}, {"mip_colormap_hot", core::Colormap::kHot},
                           {"mip_colormap_cool", core::Colormap::kCool}, {"mip_colormap_diverging", core::Colormap::kDiverging},
                           {"mip_colormap_monochrome", core::Colormap::kMonochrome}}) {
    v.push_back({.name = name, .mode = core::RenderMode::kMip, .yaw = 0.3, .pitch = 0.4, .tweak = [map](core::Scene& s) {
                   s.view.colormap = map;
                   s.channels[0].visible = false;  // the colormap shows the first visible channel (1)
                   s.view.background = {0.1f, 0.1f, 0.1f};
                 }});
  }
  return v;
}

// Thesis Fig. 3.5: a transfer function pre-quantized into an 8-bit table loses the low-intensity
// detail of deep data that the per-sample evaluation keeps. 12-bit data whose structure lives in
// the lowest 16 levels, gamma 4: on the fly every level stays distinct; through a 256-entry
// table indexed by the quantized value they collapse to two.
TEST(OnTheFlyTransferFunction, KeepsLowIntensityDetailThatAQuantizedTableLoses) {
  auto log = std::make_shared<CapturedLog>();
  auto thread = testing::start_thread(log);
  ASSERT_NE(thread, nullptr);
  const int n = 32;
  auto volume = std::make_shared<core::Volume>(glm::ivec3{n, n, 1}, core::DataType::kU16);
  auto data = volume->as<std::uint16_t>();
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) data[volume->index(x, y, 0)] = static_cast<std::uint16_t>(x / 2);  // 0..15
  data[volume->index(n - 1, n - 1, 0)] = 4095;  // the 12-bit maximum: scale = 65535 / 4095
  volume->compute_range();
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(volume);
  core::Scene scene;
  scene.channels.resize(1);
  scene.channels[0].gamma = 4.0f;
  scene.view.mode = core::RenderMode::kMip;
  scene.view.camera = core::standard_camera(core::StandardView::kTop, {n, n, 1}, 1.0, core::Projection::kOrthographic);
  scene.view.camera.ortho_height_um = n;  // exact fit: pixel (i, j) is voxel (i, j)
  auto gpu = render_sync(*thread, tp, scene, n, n);
  ASSERT_TRUE(gpu.ok()) << gpu.error().message;
  const auto twin = reference::render_reference(*tp, scene, n, n);
  EXPECT_LE(reference::compare_rgba8(gpu.value()->rgba, twin.rgba).max_abs, 1.0);

  reference::TfChannel tf;
  tf.params = scene.channels[0];
  tf.scale = volume->intensity_scale();
  std::set<int> on_the_fly;
  std::set<int> quantized;
  const int row = n / 2;  // away from the bright corner voxel
  for (int x = 0; x < n - 2; ++x) {
    on_the_fly.insert(gpu.value()->rgba[(static_cast<std::size_t>(row) * n + x) * 4]);
    const double value = tf.scale * data[volume->index(x, row, 0)] / 65535.0;
    const double table_index = std::round(value * 255.0) / 255.0;  // the 8-bit table lookup
    quantized.insert(static_cast<int>(std::lround(reference::tf_value(tf, table_index, 0.0) * 255.0)));
  }
  std::printf("[fig 3.5] distinct levels: on the fly %zu, 8-bit table %zu\n", on_the_fly.size(), quantized.size());
  EXPECT_GE(on_the_fly.size(), 14u);
  EXPECT_LE(quantized.size(), 2u);
}

INSTANTIATE_TEST_SUITE_P(Render, RaycastAccuracy, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<AccuracyCase>& info) { return info.param.name; });

}  // namespace
}  // namespace fluocast::render
