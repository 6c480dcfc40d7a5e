// Bricked rendering (issue #9): a volume forced into many small bricks renders like the whole
// volume (every mode, projection, mix, gradients, clipping); a volume twice the GPU budget renders
// with the budget respected (brick LRU counters); bricks empty under the TF are never uploaded.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <future>
#include <semaphore>
#include <stop_token>
#include <string>
#include <thread>

#include "gl_test_support.hpp"
#include "gpu/gl_objects.hpp"
#include "reference/render/reference_raycaster.hpp"
#include "render/brick_layout.hpp"
#include "render/compute.hpp"

namespace fluocast::render {
namespace {

using testing::CapturedLog;
using testing::render_sync;

struct BrickCase {
  std::string name;
  core::RenderMode mode = core::RenderMode::kDvr;
  core::Projection projection = core::Projection::kOrthographic;
  double yaw = 0.0;
  double pitch = 0.0;
  std::function<void(core::Scene&)> tweak;
};

class BrickedEqualsWhole : public ::testing::TestWithParam<BrickCase> {
 protected:
  static void SetUpTestSuite() {
    log_ = std::make_shared<CapturedLog>();
    whole_ = testing::start_thread(log_);
    RenderThreadOptions bricked;
    bricked.brick_size = 16;  // 64x64x32 -> 4 x 4 x 2 bricks
    bricked_ = testing::start_thread(log_, bricked);
  }
  static void TearDownTestSuite() {
    whole_.reset();
    bricked_.reset();
    log_.reset();
  }
  static inline std::shared_ptr<CapturedLog> log_;
  static inline std::unique_ptr<RenderThread> whole_;
  static inline std::unique_ptr<RenderThread> bricked_;
};

TEST_P(BrickedEqualsWhole, SameImageWithinTolerance) {
  ASSERT_NE(whole_, nullptr);
  ASSERT_NE(bricked_, nullptr);
  const BrickCase& c = GetParam();
  core::DemoOptions options;
  options.dims = {64, 64, 32};
  auto dataset = core::make_demo_dataset(options);
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  const int width = 64, height = 56;
  core::Scene scene = make_default_scene(dataset->info(), double(width) / height, core::StandardView::kTop, c.projection);
  scene.view.mode = c.mode;
  if (c.yaw != 0.0 || c.pitch != 0.0) core::orbit(scene.view.camera, c.yaw, c.pitch);
  if (c.tweak) c.tweak(scene);
  const auto before = bricked_->stats();
  auto whole = render_sync(*whole_, tp.value(), scene, width, height);
  auto bricked = render_sync(*bricked_, tp.value(), scene, width, height);
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  ASSERT_TRUE(bricked.ok()) << bricked.error().message;
  const auto after = bricked_->stats();
  EXPECT_EQ(after.bricked_frames, before.bricked_frames + 1);
  EXPECT_GT(after.bricks_drawn, before.bricks_drawn);
  EXPECT_EQ(whole_->stats().bricked_frames, 0u);
  const auto diff = reference::compare_rgba8(bricked.value()->rgba, whole.value()->rgba);
  double level = 0.0;
  for (std::size_t i = 0; i < whole.value()->rgba.size(); ++i) level += i % 4 != 3 ? whole.value()->rgba[i] : 0;
  level /= whole.value()->rgba.size() * 0.75;
  std::printf("[bricks] %-24s mean_abs %.3f max_abs %.0f psnr %.1f dB over8 %.4f (level %.1f, %llu passes)\n",
              c.name.c_str(), diff.mean_abs, diff.max_abs, diff.psnr_db, diff.fraction_over, level,
              static_cast<unsigned long long>(after.bricks_drawn - before.bricks_drawn));
  EXPECT_GT(level, 2.0) << "blank scene";
  EXPECT_GE(diff.psnr_db, 40.0);
  EXPECT_LE(diff.mean_abs, 0.5);
  EXPECT_LE(diff.fraction_over, 0.002);
  // DVR bricks read the opacity the front bricks left and stop where the whole ray stops (0.995):
  // the same samples composited in the same order give the same bytes (the overlay pass aside).
  if (scene.view.mode == core::RenderMode::kDvr && scene.view.shading_overlay == 0.0f && scene.view.shadow_overlay == 0.0f) {
    EXPECT_EQ(diff.max_abs, 0.0) << "bricked DVR composites exactly the whole ray's samples";
  }
  EXPECT_EQ(bricked_->stats().gl_errors, 0u);
  EXPECT_FALSE(log_->contains("GL error"));
}

std::vector<BrickCase> cases() {
  std::vector<BrickCase> v;
  v.push_back({.name = "dvr_top"});
  v.push_back({.name = "dvr_oblique", .yaw = 0.5, .pitch = 0.6});
  v.push_back({.name = "dvr_perspective", .projection = core::Projection::kPerspective, .yaw = -0.7, .pitch = 0.4});
  v.push_back({.name = "mip_oblique", .mode = core::RenderMode::kMip, .yaw = 0.3, .pitch = 0.9});
  v.push_back({.name = "dvr_shading", .yaw = 0.4, .pitch = 0.7, .tweak = [](core::Scene& s) {
                 for (auto& ch : s.channels) {
                   ch.shading = true;
                   ch.shading_strength = 0.8f;
                 }
               }});
  v.push_back({.name = "dvr_composite", .yaw = 0.3, .pitch = 0.5,
               .tweak = [](core::Scene& s) { s.view.channel_mix = core::ChannelMix::kComposite; }});
  v.push_back({.name = "dvr_layered_tone", .yaw = -0.4, .pitch = 0.5, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kLayered;
                 s.channels[0].tone.gamma = 1.6f;
               }});
  v.push_back({.name = "mip_composite", .mode = core::RenderMode::kMip, .yaw = 0.2, .pitch = 0.3,
               .tweak = [](core::Scene& s) { s.view.channel_mix = core::ChannelMix::kComposite; }});
  v.push_back({.name = "mip_colormap", .mode = core::RenderMode::kMip, .yaw = 0.6, .pitch = 0.2,
               .tweak = [](core::Scene& s) { s.view.colormap = core::Colormap::kHot; }});
  v.push_back({.name = "dvr_clip_depth_cue", .yaw = 0.5, .pitch = 0.8, .tweak = [](core::Scene& s) {
                 s.view.clip.low = {0.2f, 0.0f, 0.3f};
                 s.view.clip.high = {1.0f, 0.7f, 0.9f};
                 s.view.depth_cue = 0.6f;
               }});
  // Groups with their own mix and tone (issue #4 p3/p4 on the bricked path): a composite group
  // with a tone next to a plain channel in a layered view; a MIP depth group with a tone.
  v.push_back({.name = "dvr_group_tones", .yaw = 0.4, .pitch = 0.6, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kLayered;
                 s.groups.push_back({.name = "g", .channels = {0, 1}, .mix = core::ChannelMix::kComposite,
                                     .tone = {.gamma = 1.6f, .luminance = 1.4f}});
                 s.channels[1].tone.gamma = 0.7f;
               }});
  v.push_back({.name = "mip_group_tone", .mode = core::RenderMode::kMip, .yaw = 0.3, .pitch = 0.4,
               .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kComposite;
                 s.groups.push_back({.name = "g", .channels = {1, 2}, .tone = {.gamma = 0.6f, .luminance = 1.3f}});
               }});
  // SPEC §4 on the bricked path (issue #4 p4, #9): scale-space equalization of the view, of a
  // channel (a DVR layer, a MIP layer's whole image, a colour-mapped one) and of a group; a tone
  // over a MIP layer of several channels; the MIP shading overlay and the shadow overlay.
  v.push_back({.name = "dvr_view_equalization", .yaw = 0.4, .pitch = 0.5,
               .tweak = [](core::Scene& s) { s.view.tone.equalization = 0.7f; }});
  v.push_back({.name = "dvr_layer_equalization", .yaw = -0.3, .pitch = 0.6, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kLayered;
                 s.channels[0].tone.equalization = 0.6f;
                 s.channels[0].tone.gamma = 1.4f;
               }});
  v.push_back({.name = "mip_layer_equalization", .mode = core::RenderMode::kMip, .yaw = 0.3, .pitch = 0.4,
               .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kComposite;
                 s.channels[1].tone.equalization = 0.8f;
               }});
  v.push_back({.name = "mip_colormap_equalization", .mode = core::RenderMode::kMip, .yaw = 0.5, .pitch = 0.3,
               .tweak = [](core::Scene& s) {
                 s.view.colormap = core::Colormap::kRainbow;
                 s.view.channel_mix = core::ChannelMix::kComposite;
                 s.channels[0].tone.equalization = 0.5f;
               }});
  v.push_back({.name = "mip_group_equalization", .mode = core::RenderMode::kMip, .yaw = 0.2, .pitch = 0.5,
               .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kLayered;
                 s.groups.push_back({.name = "g", .channels = {0, 2}, .tone = {.gamma = 1.3f, .equalization = 0.6f}});
               }});
  v.push_back({.name = "dvr_group_equalization", .yaw = 0.6, .pitch = 0.4, .tweak = [](core::Scene& s) {
                 s.view.channel_mix = core::ChannelMix::kLayered;
                 s.groups.push_back({.name = "g", .channels = {1, 2}, .mix = core::ChannelMix::kComposite,
                                     .tone = {.equalization = 0.5f}});
               }});
  v.push_back({.name = "mip_shading_overlay", .mode = core::RenderMode::kMip, .yaw = 0.4, .pitch = 0.6,
               .tweak = [](core::Scene& s) { s.view.shading_overlay = 0.8f; }});
  v.push_back({.name = "dvr_shadow_overlay", .yaw = -0.5, .pitch = 0.7, .tweak = [](core::Scene& s) {
                 s.view.shadow_overlay = 0.9f;
                 s.view.shadow_direction_deg = 40.0f;
               }});
  v.push_back({.name = "mip_both_overlays", .mode = core::RenderMode::kMip, .yaw = 0.3, .pitch = 0.8,
               .tweak = [](core::Scene& s) {
                 s.view.shading_overlay = 0.6f;
                 s.view.shadow_overlay = 0.7f;
                 s.view.tone.equalization = 0.4f;
               }});
  return v;
}

INSTANTIATE_TEST_SUITE_P(Modes, BrickedEqualsWhole, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<BrickCase>& info) { return info.param.name; });

// Empty-space skipping inside bricks (issue #4 p7, #9 p1): with thresholds that leave much of the
// demo transparent, brick passes step over the empty occupancy cells inside their brick (counted)
// and the image is byte-equal to the bricked one without skipping, in every kind of brick pass
// (DVR one pass and per channel, MIP plain and refined, the overlay pass).
TEST(Bricking, EmptySpaceSkippingInsideBricksKeepsTheImage) {
  RenderThreadOptions bricked;
  bricked.brick_size = 16;  // 64x64x32 -> 4 x 4 x 2 bricks, over the whole path's 2³-voxel cells
  testing::SkippingAndPlain threads(bricked);
  ASSERT_TRUE(threads.skipping && threads.plain);
  auto& skipping = threads.skipping;
  auto& plain = threads.plain;
  auto& log = threads.log;
  core::DemoOptions options;
  options.dims = {64, 64, 32};
  auto dataset = core::make_demo_dataset(options);
  auto tp = dataset->timepoint(0).value();
  struct SkipCase {
    const char* name;
    core::RenderMode mode;
    std::function<void(core::Scene&)> tweak;
  };
  const std::vector<SkipCase> cases = {
      {"dvr", core::RenderMode::kDvr, nullptr},
      {"dvr_composite_shading", core::RenderMode::kDvr,
       [](core::Scene& s) {
         s.view.channel_mix = core::ChannelMix::kComposite;
         s.channels[0].shading = true;
       }},
      {"mip_refined", core::RenderMode::kMip, nullptr},
      {"mip_soft_edge", core::RenderMode::kMip, [](core::Scene& s) { s.channels[1].soft_threshold = 0.0f; }},
      {"dvr_shadow_overlay", core::RenderMode::kDvr, [](core::Scene& s) { s.view.shadow_overlay = 0.8f; }},
  };
  for (const SkipCase& c : cases) {
    core::Scene scene = make_default_scene(dataset->info(), 1.0);
    core::orbit(scene.view.camera, 0.4, 0.7);
    scene.view.mode = c.mode;
    for (auto& ch : scene.channels) {
      ch.low_threshold = 0.3f;
      ch.soft_threshold = 0.05f;
    }
    if (c.tweak) c.tweak(scene);
    const RenderStats before = skipping->stats();
    auto a = render_sync(*skipping, tp, scene, 40, 40);
    auto b = render_sync(*plain, tp, scene, 40, 40);
    ASSERT_TRUE(a.ok() && b.ok());
    const RenderStats after = skipping->stats();
    const auto skipped = after.samples_skipped - before.samples_skipped;
    const auto passes = after.brick_passes_skipping - before.brick_passes_skipping;
    std::printf("[brick-skip] %-22s %llu samples skipped in %llu of %llu brick passes\n", c.name,
                static_cast<unsigned long long>(skipped), static_cast<unsigned long long>(passes),
                static_cast<unsigned long long>(after.bricks_drawn - before.bricks_drawn));
    EXPECT_EQ(after.bricked_frames, before.bricked_frames + 1) << c.name;
    EXPECT_GT(passes, 0u) << c.name;
    EXPECT_GT(skipped, 1000u) << c.name;
    EXPECT_EQ(a.value()->rgba, b.value()->rgba) << c.name;
    // The camera moves: the pass keeps its grid (built once above) and still skips the same way.
    core::orbit(scene.view.camera, 0.3, 0.1);
    ++scene.revision;
    const RenderStats moved_before = skipping->stats();
    auto moved = render_sync(*skipping, tp, scene, 40, 40);
    auto moved_plain = render_sync(*plain, tp, scene, 40, 40);
    ASSERT_TRUE(moved.ok() && moved_plain.ok());
    const RenderStats moved_after = skipping->stats();
    EXPECT_EQ(moved_after.occupancy_builds, moved_before.occupancy_builds) << c.name;
    EXPECT_GT(moved_after.occupancy_reuses, moved_before.occupancy_reuses) << c.name;
    EXPECT_GT(moved_after.brick_passes_skipping, moved_before.brick_passes_skipping) << c.name;
    EXPECT_EQ(moved.value()->rgba, moved_plain.value()->rgba) << c.name << " (moved)";
  }
  EXPECT_EQ(plain->stats().brick_passes_skipping, 0u);
  EXPECT_EQ(skipping->stats().gl_errors, 0u);
  EXPECT_FALSE(log->contains("GL error"));
}

// The occupancy cells of an in-memory bricked channel come from a worker (issue #9: time to first
// frame): held at the worker's gate, the first frames return without them and skip only whole
// bricks; once they are posted the next frame builds the pass's grid once and skips inside bricks.
// Every image equals the one rendered without skipping.
TEST(Bricking, InBrickCellsComeFromAWorkerAndTheFirstFrameDoesNotWaitForThem) {
  std::counting_semaphore<64> gate_open(0), posted(0);
  std::atomic<int> reached = 0;
  RenderThreadOptions bricked;
  bricked.brick_size = 16;
  bricked.cells_on_worker_min_voxels = 0;  // the demo's channels are small
  bricked.cell_worker_gate = [&](std::stop_token stop) {
    ++reached;
    std::stop_callback wake(stop, [&] { gate_open.release(); });  // shutdown opens it
    gate_open.acquire();
  };
  bricked.cell_worker_posted = [&] { posted.release(); };
  testing::SkippingAndPlain threads(bricked);
  ASSERT_TRUE(threads.skipping && threads.plain);
  RenderThread& skipping = *threads.skipping;
  RenderThread& plain = *threads.plain;
  core::DemoOptions demo;
  demo.dims = {64, 64, 32};
  const auto dataset = core::make_demo_dataset(demo);
  const auto tp = dataset->timepoint(0).value();
  const int channels = static_cast<int>(tp->channels.size());
  core::Scene scene = make_default_scene(dataset->info(), 1.0);
  core::orbit(scene.view.camera, 0.4, 0.7);
  for (auto& ch : scene.channels) {
    ch.low_threshold = 0.3f;
    ch.soft_threshold = 0.05f;
  }
  const auto frame = [&](const char* name, bool skips_inside) {
    ++scene.revision;
    const RenderStats before = skipping.stats();
    auto a = render_sync(skipping, tp, scene, 40, 40);
    auto b = render_sync(plain, tp, scene, 40, 40);
    ASSERT_TRUE(a.ok() && b.ok()) << name;
    const RenderStats after = skipping.stats();
    EXPECT_EQ(after.bricked_frames, before.bricked_frames + 1) << name;
    if (skips_inside) {
      EXPECT_GT(after.brick_passes_skipping - before.brick_passes_skipping, 0u) << name;
      EXPECT_GT(after.samples_skipped - before.samples_skipped, 1000u) << name;
    } else {
      EXPECT_EQ(after.brick_passes_skipping, before.brick_passes_skipping) << name;
      EXPECT_EQ(after.samples_skipped, before.samples_skipped) << name;
      EXPECT_EQ(after.occupancy_builds, before.occupancy_builds) << name;
    }
    EXPECT_EQ(a.value()->rgba, b.value()->rgba) << name;
  };
  frame("first frame, the cells held at the gate", false);
  EXPECT_GE(reached.load(), 1) << "the first frame returned while its cells were being computed";
  core::orbit(scene.view.camera, 0.2, 0.1);
  frame("second frame, still held", false);
  for (int i = 0; i < channels; ++i) gate_open.release();
  for (int i = 0; i < channels; ++i) {
    ASSERT_TRUE(posted.try_acquire_for(std::chrono::seconds(60))) << "channel " << i << "'s cells";
  }
  EXPECT_EQ(reached.load(), channels) << "one computation per channel volume";
  const RenderStats before = skipping.stats();
  core::orbit(scene.view.camera, 0.2, 0.1);
  frame("the cells arrived", true);
  EXPECT_EQ(skipping.stats().occupancy_builds, before.occupancy_builds + 1) << "the grid is built once";
  core::orbit(scene.view.camera, 0.3, 0.0);
  frame("orbit", true);
  EXPECT_EQ(skipping.stats().occupancy_builds, before.occupancy_builds + 1) << "and kept";
  EXPECT_EQ(reached.load(), channels) << "the cells are not computed again";
  EXPECT_EQ(skipping.stats().gl_errors, 0u);
}

// Destroying the render thread while the worker computes (held at its gate, or over a larger
// volume) returns and leaves no GL object behind.
TEST(Bricking, DestroyingWhileCellsAreComputedIsClean) {
  for (bool held : {true, false}) {
    {
      // Held: the gate opens only at shutdown. Computing: it opens once the first frame is done,
      // and the thread is destroyed right after, while the worker goes through 48 MiB of voxels (3 channels).
      std::counting_semaphore<64> gate_open(0);
      RenderThreadOptions bricked;
      bricked.brick_size = held ? 16 : 64;
      bricked.cells_on_worker_min_voxels = 0;
      bricked.cell_worker_gate = [&](std::stop_token stop) {
        std::stop_callback wake(stop, [&] { gate_open.release(); });
        gate_open.acquire();
      };
      auto log = std::make_shared<CapturedLog>();
      auto thread = testing::start_thread(log, bricked);
      ASSERT_NE(thread, nullptr);
      core::DemoOptions options;
      options.dims = held ? glm::ivec3(64, 64, 32) : glm::ivec3(256, 256, 128);
      auto dataset = core::make_demo_dataset(options);
      auto tp = dataset->timepoint(0).value();
      core::Scene scene = make_default_scene(dataset->info(), 1.0);
      for (auto& ch : scene.channels) ch.low_threshold = 0.3f;
      ASSERT_TRUE(render_sync(*thread, tp, scene, 24, 24).ok());
      EXPECT_EQ(thread->stats().brick_passes_skipping, 0u) << "no cells yet";
      if (!held) gate_open.release(64);
      thread.reset();
    }
    EXPECT_EQ(gpu::live_gl_objects(), 0) << (held ? "held" : "computing");
  }
}

// A 128x128x64 u16 volume (2 MiB) under a 1 MiB budget is bricked automatically; the LRU keeps the
// resident bricks under the budget while every frame still draws the whole volume.
TEST(Bricking, VolumeTwiceTheBudgetRendersWithinIt) {
  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions budgeted;
  budgeted.gpu_budget_mb = 1;
  auto thread = testing::start_thread(log, budgeted);
  auto whole_thread = testing::start_thread(log);
  ASSERT_NE(thread, nullptr);
  ASSERT_NE(whole_thread, nullptr);
  core::DemoOptions options;
  options.dims = {128, 128, 64};
  auto dataset = core::make_demo_dataset(options);
  core::DatasetInfo info = dataset->info();
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  // One channel: 2 MiB of u16, twice the budget.
  auto single = std::make_shared<core::Timepoint>();
  single->channels.push_back(tp.value()->channels[0]);
  info.channel_count = 1;
  info.channels.resize(1);
  ASSERT_EQ(single->channels[0]->byte_size(), std::size_t{2} << 20);
  core::Scene scene = make_default_scene(info, 1.0);
  core::orbit(scene.view.camera, 0.4, 0.5);
  std::shared_ptr<const core::Timepoint> frame_tp = single;
  for (int frame = 0; frame < 3; ++frame) {
    core::orbit(scene.view.camera, 0.2, 0.0);
    ++scene.revision;
    auto image = render_sync(*thread, frame_tp, scene, 48, 48);
    ASSERT_TRUE(image.ok()) << image.error().message;
    auto whole = render_sync(*whole_thread, frame_tp, scene, 48, 48);
    ASSERT_TRUE(whole.ok()) << whole.error().message;
    const auto diff = reference::compare_rgba8(image.value()->rgba, whole.value()->rgba);
    EXPECT_LE(diff.mean_abs, 0.5) << "frame " << frame;
  }
  const RenderStats s = thread->stats();
  std::printf("[budget] frames %llu bricks drawn %llu uploads %llu evictions %llu reuses %llu peak %zu B (budget %d B)\n",
              static_cast<unsigned long long>(s.bricked_frames), static_cast<unsigned long long>(s.bricks_drawn),
              static_cast<unsigned long long>(s.brick_uploads), static_cast<unsigned long long>(s.brick_evictions),
              static_cast<unsigned long long>(s.brick_texture_reuses), s.brick_peak_bytes, 1 << 20);
  EXPECT_EQ(s.bricked_frames, 3u);
  EXPECT_LE(s.brick_peak_bytes, std::size_t{1} << 20);
  EXPECT_LE(s.brick_bytes, std::size_t{1} << 20);
  EXPECT_GT(s.brick_evictions, 0u) << "the volume cannot be resident at once";
  EXPECT_GT(s.brick_texture_reuses, 0u) << "an evicted brick's texture takes the next brick of its shape";
  EXPECT_LE(s.brick_texture_reuses, s.brick_uploads);
  EXPECT_GT(s.brick_upload_bytes, std::uint64_t{1} << 20);
  EXPECT_EQ(s.brick_over_budget, 0u);
  EXPECT_EQ(s.texture_bytes, 0u) << "no whole-volume texture";
  EXPECT_EQ(s.gl_errors, 0u);
}

// Data in one corner only: bricks whose values are all under the low threshold are culled before
// upload, and the image still equals the whole-volume render.
TEST(Bricking, EmptyBricksAreNeverUploaded) {
  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions bricked;
  bricked.brick_size = 16;
  auto thread = testing::start_thread(log, bricked);
  auto whole_thread = testing::start_thread(log);
  ASSERT_NE(thread, nullptr);
  auto volume = std::make_shared<core::Volume>(glm::ivec3(64, 64, 32), core::DataType::kU8, glm::dvec3(0.5));
  for (int z = 0; z < 12; ++z)
    for (int y = 0; y < 20; ++y)
      for (int x = 0; x < 20; ++x) volume->as<std::uint8_t>()[volume->index(x, y, z)] = static_cast<std::uint8_t>(80 + 5 * ((x + y + z) % 30));
  volume->compute_range();
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(volume);
  core::DatasetInfo info;
  info.dims = volume->dims();
  info.channel_count = 1;
  info.voxel_size_um = glm::dvec3(0.5);
  info.channels.resize(1);
  core::Scene scene = make_default_scene(info, 1.0);
  core::orbit(scene.view.camera, 0.3, 0.6);
  scene.channels[0].low_threshold = 0.1f;
  std::shared_ptr<const core::Timepoint> frame_tp = tp;
  auto image = render_sync(*thread, frame_tp, scene, 48, 48);
  auto whole = render_sync(*whole_thread, frame_tp, scene, 48, 48);
  ASSERT_TRUE(image.ok()) << image.error().message;
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  const RenderStats s = thread->stats();
  const BrickLayout layout = make_brick_layout(volume->dims(), 16);
  // Data in x,y < 20 and z < 12 (+ a 2-voxel apron): bricks (0..1, 0..1, 0) hold it.
  EXPECT_EQ(s.brick_uploads, 4u) << "of " << layout.bricks.size() << " bricks";
  EXPECT_EQ(s.bricks_drawn, 4u);
  EXPECT_EQ(s.bricks_culled, layout.bricks.size() - 4u);
  const auto diff = reference::compare_rgba8(image.value()->rgba, whole.value()->rgba);
  EXPECT_LE(diff.mean_abs, 0.5);
  EXPECT_GE(diff.psnr_db, 40.0);
}

// Several views of a bricked volume (issue #4 p.6 with issue #9): side by side and 2x2 layouts of
// orthographic and perspective, DVR and MIP cameras drawn in bricks equal the same tiled frames
// drawn from whole textures, every view through the bricked path.
TEST(Bricking, SeveralViewsOfABrickedVolume) {
  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions forced;
  forced.brick_size = 16;
  auto thread = testing::start_thread(log, forced);
  auto whole_thread = testing::start_thread(log);
  ASSERT_NE(thread, nullptr);
  ASSERT_NE(whole_thread, nullptr);
  core::DemoOptions options;
  options.dims = {64, 64, 32};
  auto dataset = core::make_demo_dataset(options);
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  const int width = 64, height = 48;
  const glm::dvec3 extent = dataset_extent_um(dataset->info());
  for (auto layout : {core::ViewLayout::kSideBySide, core::ViewLayout::kQuad}) {
    core::Scene scene = make_default_scene(dataset->info(), 1.0);
    scene.layout = layout;
    core::orbit(scene.view.camera, 0.4, 0.5);
    const core::StandardView directions[3] = {core::StandardView::kFront, core::StandardView::kRight,
                                              core::StandardView::kBottom};
    for (int v = 1; v < core::view_count(layout); ++v) {
      core::ViewParams view = scene.view;
      const auto tile = core::view_tile(layout, v, width, height);
      view.camera = core::standard_camera(directions[v - 1], extent, double(tile.width) / tile.height,
                                          v == 2 ? core::Projection::kPerspective : core::Projection::kOrthographic);
      core::orbit(view.camera, 0.3, 0.2);
      if (v == 1) view.mode = core::RenderMode::kMip;
      scene.extra_views.push_back(view);
    }
    const auto before = thread->stats();
    auto bricked = render_sync(*thread, tp.value(), scene, width, height);
    auto whole = render_sync(*whole_thread, tp.value(), scene, width, height);
    ASSERT_TRUE(bricked.ok()) << bricked.error().message;
    ASSERT_TRUE(whole.ok()) << whole.error().message;
    const auto after = thread->stats();
    EXPECT_EQ(after.bricked_frames - before.bricked_frames, static_cast<std::uint64_t>(core::view_count(layout)))
        << "every view drawn in bricks";
    EXPECT_EQ(after.texture_bytes, 0u) << "no whole-volume texture";
    const auto diff = reference::compare_rgba8(bricked.value()->rgba, whole.value()->rgba);
    std::printf("[bricks] %d views: mean_abs %.3f max_abs %.0f psnr %.1f dB over8 %.4f\n", core::view_count(layout),
                diff.mean_abs, diff.max_abs, diff.psnr_db, diff.fraction_over);
    EXPECT_GE(diff.psnr_db, 40.0);
    EXPECT_LE(diff.mean_abs, 0.5);
    EXPECT_LE(diff.fraction_over, 0.002);
  }
  EXPECT_EQ(thread->stats().gl_errors, 0u);
  EXPECT_FALSE(log->contains("GL error"));
}

// The layer cache on the bricked path (issue #4 p.7): a volume forced into 72 bricks; a 2D-only
// change (view tone, background, a channel's tone) casts no brick, a change of one channel casts
// one layer image, in DVR and MIP, depth and composite mix; every such frame equals the same
// scene drawn with no cached layers, byte for byte.
TEST(Bricking, OnlyChangedLayersAreRecastInBricks) {
  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions forced;
  forced.brick_size = 8;  // 48x48x16 -> 6 x 6 x 2 bricks
  auto thread = testing::start_thread(log, forced);
  ASSERT_NE(thread, nullptr);
  auto dataset = testing::small_demo();
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  constexpr int kSize = 40;
  const auto draw = [&](const core::Scene& s, std::uint64_t key) {
    auto image = render_sync(*thread, tp.value(), s, kSize, kSize, key);
    EXPECT_TRUE(image.ok()) << (image.ok() ? "" : image.error().message);
    return image.ok() ? image.value()->rgba : std::vector<std::uint8_t>{};
  };
  std::uint64_t fresh_key = 1000;
  std::uint64_t key = 1;
  for (auto mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    for (auto mix : {core::ChannelMix::kDepth, core::ChannelMix::kComposite}) {
      const std::string name = std::string(mode == core::RenderMode::kMip ? "mip" : "dvr") +
                               (mix == core::ChannelMix::kDepth ? " depth" : " composite");
      core::Scene s = make_default_scene(dataset->info(), 1.0);
      core::orbit(s.view.camera, 0.4, 0.5);
      s.view.mode = mode;
      s.view.channel_mix = mix;
      ++key;
      draw(s, key);
      const int channels = static_cast<int>(s.channels.size());
      // Images of the frame: DVR of one plain layer is one image; MIP keeps one per channel.
      const int images = mode == core::RenderMode::kDvr && mix == core::ChannelMix::kDepth ? 1 : channels;
      struct Step {
        const char* what;
        std::function<void(core::Scene&)> tweak;
        int cast;
      };
      std::vector<Step> steps = {
          {"view tone and background", [](core::Scene& t) {
             t.view.tone = {.gamma = 1.7f, .luminance = 1.3f};
             t.view.background = {0.1f, 0.0f, 0.2f};
           }, 0},
          {"one channel's threshold", [](core::Scene& t) { t.channels[1].low_threshold = 0.2f; }, 1},
      };
      if (mix == core::ChannelMix::kComposite) {
        steps.push_back({"one channel's tone", [](core::Scene& t) { t.channels[2].tone = {.gamma = 0.6f, .luminance = 1.3f}; }, 0});
      }
      for (const Step& step : steps) {
        step.tweak(s);
        ++s.revision;
        const RenderStats before = thread->stats();
        const auto cached = draw(s, key);
        const RenderStats after = thread->stats();
        EXPECT_EQ(after.bricked_frames - before.bricked_frames, 1u) << name << ": " << step.what;
        EXPECT_EQ(after.layers_cast - before.layers_cast, static_cast<std::uint64_t>(step.cast)) << name << ": " << step.what;
        EXPECT_EQ(after.layers_reused - before.layers_reused, static_cast<std::uint64_t>(images - step.cast))
            << name << ": " << step.what;
        if (step.cast == 0) {
          EXPECT_EQ(after.bricks_drawn, before.bricks_drawn) << name << ": " << step.what << " drew bricks";
          EXPECT_EQ(after.frames_2d_only - before.frames_2d_only, 1u) << name << ": " << step.what;
        }
        const auto uncached = draw(s, fresh_key++);
        EXPECT_GT(thread->stats().layers_cast - after.layers_cast, 0u) << "the fresh frame casts";
        EXPECT_EQ(cached, uncached) << name << ": " << step.what << " differs from an uncached render";
      }
    }
  }
  EXPECT_GT(thread->stats().layer_cache_bytes, 0u);
  EXPECT_EQ(thread->stats().gl_errors, 0u);
  EXPECT_FALSE(log->contains("GL error"));
}

}  // namespace
}  // namespace fluocast::render

namespace fluocast::render {
namespace {

// Interactive jobs draw the pyramid level matching the pixel footprint once the background build
// is done (RenderedImage::level > 0); stills stay at full resolution; both paths (whole textures
// and bricks) draw levels, and the coarse image resembles the full one.
TEST(Multiresolution, InteractiveDrawsACoarserLevelStillsFullResolution) {
  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions whole;
  whole.multiresolution_min_voxels = 0;  // the 128x128x32 test volume is below the default
  RenderThreadOptions bricked = whole;
  bricked.brick_size = 16;
  for (RenderThreadOptions options : {whole, bricked}) {
    auto thread = testing::start_thread(log, options);
    ASSERT_NE(thread, nullptr);
    core::DemoOptions demo;
    demo.dims = {128, 128, 32};
    demo.voxel_size_um = {0.5, 0.5, 0.5};
    auto dataset = core::make_demo_dataset(demo);
    auto tp = dataset->timepoint(0);
    ASSERT_TRUE(tp.ok());
    core::Scene scene = make_default_scene(dataset->info(), 1.0, core::StandardView::kTop);
    core::orbit(scene.view.camera, 0.3, 0.4);
    scene.view.mode = core::RenderMode::kMip;
    const int size = 32;  // 64 µm box over 32 pixels: 2 µm per pixel, 4 base voxels
    auto still = render_sync(*thread, tp.value(), scene, size, size);
    ASSERT_TRUE(still.ok()) << still.error().message;
    EXPECT_EQ(still.value()->level, 0);
    std::shared_ptr<const RenderedImage> coarse;
    for (int attempt = 0; attempt < 200; ++attempt) {
      ++scene.revision;
      auto promise = std::make_shared<std::promise<testing::ImageResult>>();
      auto future = promise->get_future();
      RenderJob job;
      job.timepoint = tp.value();
      job.scene = scene;
      job.width = job.height = size;
      job.interactive = true;
      job.on_done = [promise](testing::ImageResult r) { promise->set_value(std::move(r)); };
      thread->submit(1, std::move(job));
      auto result = future.get();
      ASSERT_TRUE(result.ok()) << result.error().message;
      if (result.value()->level > 0) {
        coarse = result.value();
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_NE(coarse, nullptr) << "the pyramid never became ready";
    EXPECT_EQ(coarse->level, 2);  // 2 µm pixels: level 2 has 2 µm voxels
    EXPECT_GE(thread->stats().coarse_frames, 1u);
    const auto diff = reference::compare_rgba8(coarse->rgba, still.value()->rgba);
    std::printf("[levels] %s level %d vs full: mean_abs %.2f psnr %.1f dB\n", options.brick_size ? "bricked" : "whole",
                coarse->level, diff.mean_abs, diff.psnr_db);
    // Averaging lowers noisy MIP peaks: similar, not equal (20.7 dB on llvmpipe).
    EXPECT_GE(diff.psnr_db, 17.0);
    EXPECT_EQ(thread->stats().gl_errors, 0u);
  }
}

// Bricks and whole-volume textures share one GPU budget: a bricked still of a volume 3x the
// budget, then interactive frames of a coarse level (a whole texture), then the still again: the
// bricks and textures resident together never exceed the budget.
TEST(Multiresolution, BricksAndLevelTexturesShareTheBudget) {
  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions options;
  options.gpu_budget_mb = 1;
  options.multiresolution_min_voxels = 0;
  auto thread = testing::start_thread(log, options);
  ASSERT_NE(thread, nullptr);
  core::DemoOptions demo;
  demo.dims = {128, 128, 32};
  demo.voxel_size_um = {0.5, 0.5, 0.5};
  auto dataset = core::make_demo_dataset(demo);
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  std::size_t bytes = 0;
  for (const auto& c : tp.value()->channels) bytes += c->byte_size();
  ASSERT_GE(bytes, std::size_t{2} << 20) << "the volume must exceed the 1 MiB budget";
  core::Scene scene = make_default_scene(dataset->info(), 1.0, core::StandardView::kTop);
  core::orbit(scene.view.camera, 0.3, 0.4);
  const std::size_t budget = std::size_t{1} << 20;
  auto render = [&](bool interactive) -> int {
    ++scene.revision;
    auto promise = std::make_shared<std::promise<testing::ImageResult>>();
    auto future = promise->get_future();
    RenderJob job;
    job.timepoint = tp.value();
    job.scene = scene;
    job.width = job.height = 32;
    job.interactive = interactive;
    job.on_done = [promise](testing::ImageResult r) { promise->set_value(std::move(r)); };
    thread->submit(1, std::move(job));
    auto result = future.get();
    EXPECT_TRUE(result.ok()) << result.error().message;
    const RenderStats s = thread->stats();
    EXPECT_LE(s.brick_bytes + s.texture_bytes, budget)
        << (interactive ? "interactive" : "still") << ": bricks " << s.brick_bytes << " + textures " << s.texture_bytes;
    return result.ok() ? result.value()->level : -1;
  };
  EXPECT_EQ(render(false), 0);
  const auto after_still = thread->stats();
  EXPECT_GT(after_still.bricked_frames, 0u);
  EXPECT_GT(after_still.brick_bytes, budget / 2) << "the still filled the budget with bricks";
  int level = 0;
  for (int attempt = 0; attempt < 200 && level == 0; ++attempt) {
    level = render(true);
    if (level == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GT(level, 0) << "the pyramid never became ready";
  EXPECT_GT(thread->stats().texture_bytes, 0u) << "the coarse level is a whole texture";
  EXPECT_EQ(render(false), 0);
  EXPECT_EQ(render(true), level);
  const RenderStats s = thread->stats();
  std::printf("[shared budget] bricks %zu + textures %zu <= %zu B, brick evictions %llu, over budget %llu\n",
              s.brick_bytes, s.texture_bytes, budget, static_cast<unsigned long long>(s.brick_evictions),
              static_cast<unsigned long long>(s.brick_over_budget));
  EXPECT_EQ(s.brick_over_budget, 0u);
  EXPECT_EQ(s.gl_errors, 0u);
}

// Compute jobs (segmentation, analysis) take whole channel textures: under a GPU budget already
// filled with bricks, the bricks make room for them.
TEST(Bricking, ComputeTexturesShareTheBudgetWithBricks) {
  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions budgeted;
  budgeted.gpu_budget_mb = 1;
  auto thread = testing::start_thread(log, budgeted);
  ASSERT_NE(thread, nullptr);
  core::DemoOptions demo;
  demo.dims = {128, 128, 32};
  demo.voxel_size_um = {0.5, 0.5, 0.5};
  auto dataset = core::make_demo_dataset(demo);
  auto big = dataset->timepoint(0);
  ASSERT_TRUE(big.ok());
  core::Scene scene = make_default_scene(dataset->info(), 1.0);
  ASSERT_TRUE(render_sync(*thread, big.value(), scene, 32, 32).ok());
  const std::size_t budget = std::size_t{1} << 20;
  EXPECT_GT(thread->stats().brick_bytes, budget / 2) << "the bricked frame filled the budget";
  // A 64 x 64 x 32 u16 channel (256 KiB) for a compute job.
  auto small = std::make_shared<core::Timepoint>();
  auto volume = std::make_shared<core::Volume>(glm::ivec3(64, 64, 32), core::DataType::kU16, glm::dvec3(0.5));
  volume->compute_range();
  small->channels.push_back(volume);
  std::shared_ptr<const core::Timepoint> small_tp = small;
  std::promise<core::Status> done;
  auto finished = done.get_future();
  ComputeJob job;
  job.slice = [small_tp](ComputeContext& ctx) -> core::Result<bool> {
    auto id = ctx.channel_texture(small_tp, 0);
    if (!id) return id.error();
    return true;
  };
  job.on_done = [&done](core::Status status) { done.set_value(status); };
  thread->submit_compute(2, std::move(job));
  ASSERT_EQ(finished.wait_for(std::chrono::seconds(60)), std::future_status::ready);
  const auto status = finished.get();
  ASSERT_TRUE(status.ok()) << status.error().message;
  const RenderStats s = thread->stats();
  EXPECT_EQ(s.texture_bytes, volume->byte_size());
  EXPECT_LE(s.brick_bytes + s.texture_bytes, budget) << "bricks " << s.brick_bytes << " + textures " << s.texture_bytes;
  EXPECT_EQ(s.gl_errors, 0u);
}

}  // namespace
}  // namespace fluocast::render
