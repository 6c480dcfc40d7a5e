// The tone-mapping weight map of live strokes (SPEC §6, thesis Fig. 4.9) on a render thread:
// the GPU map (segment/weight_map.hpp through the compute context) against its CPU twin
// (tests/reference/segment/weight_map_reference) for view gamma, luminance, equalization and a
// per-channel tone in composite mode; and the effect it must have on a stroke: a tube that the
// view's tone mapping darkens below the seed threshold no longer seeds, a tube it leaves bright
// seeds exactly as before, and the GPU stroke agrees with the CPU twin given the twin's map.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/dataset.hpp"
#include "core/scene.hpp"
#include "reference/segment/paint_reference.hpp"
#include "reference/segment/synthetic_tubes.hpp"
#include "reference/segment/weight_map_reference.hpp"
#include "render/compute.hpp"
#include "render/render_thread.hpp"
#include "segment/live_selection.hpp"
#include "segment/weight_map.hpp"

namespace fluocast::segment {
namespace {

using namespace std::chrono_literals;

constexpr glm::ivec3 kDims{64, 64, 32};
const Viewport kView{96, 96};
constexpr double kBrightX = 20.0;  // tube centre lines along y, at z = 16
constexpr double kDimX = 44.0;
constexpr double kTubeRadius = 5.0;

// Tube "bright" (0.9) at x = 20 over rows y < 44 and tube "dim" (0.4) at x = 44 over rows
// y >= 16 (not symmetric in y, so a flipped map shows), empty background. A second, uniformly
// bright channel exists so the map can be shown to ignore it.
std::shared_ptr<const core::Timepoint> make_timepoint() {
  auto tubes = std::make_shared<core::Volume>(kDims, core::DataType::kU8);
  auto other = std::make_shared<core::Volume>(kDims, core::DataType::kU8);
  auto v = tubes->as<std::uint8_t>();
  auto o = other->as<std::uint8_t>();
  std::size_t i = 0;
  for (int z = 0; z < kDims.z; ++z) {
    for (int y = 0; y < kDims.y; ++y) {
      for (int x = 0; x < kDims.x; ++x, ++i) {
        auto inside = [&](double cx) { return std::hypot(x + 0.5 - cx, z + 0.5 - 16.0) <= kTubeRadius; };
        v[i] = inside(kBrightX) && y < 44 ? 230 : inside(kDimX) && y >= 16 ? 102 : 0;
        o[i] = 200;
      }
    }
  }
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels = {tubes, other};
  return tp;
}

// The mask of one tube's cylinder (255 inside), for counting what a stroke selected there.
core::Volume tube_truth(double cx) {
  core::Volume t(kDims, core::DataType::kU8);
  auto v = t.as<std::uint8_t>();
  std::size_t i = 0;
  for (int z = 0; z < kDims.z; ++z) {
    for (int y = 0; y < kDims.y; ++y) {
      for (int x = 0; x < kDims.x; ++x, ++i) {
        v[i] = std::hypot(x + 0.5 - cx, z + 0.5 - 16.0) <= kTubeRadius + 1.0 ? 255 : 0;
      }
    }
  }
  return t;
}

std::size_t selected_in(const core::Volume& mask, const core::Volume& truth) {
  const auto m = mask.as<std::uint8_t>();
  const auto t = truth.as<std::uint8_t>();
  std::size_t n = 0;
  for (std::size_t i = 0; i < m.size(); ++i) n += (m[i] >= 128 && t[i] != 0) ? 1 : 0;
  return n;
}

// A stroke along y over both tubes: the inner disk (r1 = 30 px of a 96 px view of 64 voxels)
// covers both, growth is hard-stopped below τ (value falloff 0).
StrokeRequest stroke_over_both(const core::Volume& channel) {
  BrushSettings brush;
  brush.inner_radius_px = 30.0;
  brush.outer_radius_px = 40.0;
  brush.seed_threshold = 0.3;
  brush.value_falloff = 0.0;
  brush.iterations = 4;
  brush.scale_iterations_with_size = false;
  brush.pressure_scales_size = false;
  return reference::stroke_over_voxels(channel, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                       {{kBrightX, 32.0, 16.0}, {kDimX, 32.0, 16.0}}, brush);
}

core::Scene base_scene(const core::Camera& camera) {
  core::Scene scene;
  scene.channels.resize(2);
  scene.channels[0].color = glm::vec3(0.2f, 1.0f, 0.3f);  // green: the ratio uses max(r,g,b)
  scene.channels[1].color = glm::vec3(1.0f, 0.0f, 1.0f);
  scene.view.camera = camera;
  return scene;
}

class WeightMapGl : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto thread = render::RenderThread::start({});
    ASSERT_TRUE(thread.ok()) << thread.error().message;
    thread_ = std::move(*thread);
  }
  static void TearDownTestSuite() { thread_.reset(); }
  void SetUp() override { ASSERT_NE(thread_, nullptr); }

  // segment::render_weight_map inside a compute job (the path live strokes take).
  static core::Result<WeightMap> gpu_map(const std::shared_ptr<const core::Timepoint>& tp, const core::Scene& scene,
                                         int channel, const core::Camera& camera,
                                         render::RenderThread* thread = nullptr) {
    auto result = std::make_shared<std::optional<core::Result<WeightMap>>>();
    std::promise<core::Status> done;
    auto f = done.get_future();
    render::ComputeJob job;
    job.slice = [=](render::ComputeContext& ctx) -> core::Result<bool> {
      *result = render_weight_map(ctx, tp, scene, channel, camera, kView);
      return true;
    };
    job.on_done = [&done](core::Status s) { done.set_value(s); };
    (thread != nullptr ? *thread : *thread_).submit_compute(1, std::move(job));
    if (f.wait_for(120s) != std::future_status::ready) return core::make_error(core::ErrorCode::kInternal, "timeout");
    if (auto s = f.get(); !s) return s.error();
    return std::move(**result);
  }

  static core::Result<SelectionOutcome> run_stroke(const std::shared_ptr<const core::Timepoint>& tp, StrokeSpec spec,
                                                   std::uint64_t key, render::RenderThread* thread = nullptr) {
    std::promise<core::Result<SelectionOutcome>> done;
    auto f = done.get_future();
    spec.timepoint = tp;
    (thread != nullptr ? *thread : *thread_).submit_compute(key, make_stroke_job(std::move(spec), {}, [&done](core::Result<SelectionOutcome> r) {
                              done.set_value(std::move(r));
                            }));
    if (f.wait_for(120s) != std::future_status::ready) return core::make_error(core::ErrorCode::kInternal, "timeout");
    return f.get();
  }

  static inline std::unique_ptr<render::RenderThread> thread_;
};

struct MapDiff {
  double mean_abs = 0.0;
  double max_abs = 0.0;
  double fraction_over = 0.0;  // pixels differing by more than 0.02 + 2% of the twin's weight
  double max_deviation_from_one = 0.0;
};

MapDiff compare(const WeightMap& gpu, const WeightMap& cpu) {
  MapDiff d;
  std::size_t over = 0;
  for (std::size_t i = 0; i < cpu.weights.size(); ++i) {
    const double e = std::abs(static_cast<double>(gpu.weights[i]) - cpu.weights[i]);
    d.mean_abs += e;
    d.max_abs = std::max(d.max_abs, e);
    if (e > 0.02 + 0.02 * cpu.weights[i]) ++over;
    d.max_deviation_from_one = std::max(d.max_deviation_from_one, std::abs(cpu.weights[i] - 1.0));
  }
  d.mean_abs /= static_cast<double>(cpu.weights.size());
  d.fraction_over = static_cast<double>(over) / static_cast<double>(cpu.weights.size());
  return d;
}

TEST_F(WeightMapGl, MatchesTheCpuTwinForEveryTonePass) {
  const auto tp = make_timepoint();
  const auto camera = stroke_over_both(*tp->channels[0]).camera;
  struct Case {
    std::string name;
    std::function<void(core::Scene&)> set;
  };
  const std::vector<Case> cases = {
      {"view_gamma", [](core::Scene& s) { s.view.tone.gamma = 0.5f; }},
      {"view_luminance", [](core::Scene& s) { s.view.tone.luminance = 0.6f; }},
      {"view_equalization", [](core::Scene& s) { s.view.tone.equalization = 0.7f; }},
      {"composite_channel_tone", [](core::Scene& s) {
         s.view.channel_mix = core::ChannelMix::kComposite;
         s.channels[0].tone.gamma = 2.0f;
         s.channels[1].tone.luminance = 1.8f;  // the other channel's tone must not matter
       }},
      {"mip_gamma_luminance", [](core::Scene& s) {
         s.view.mode = core::RenderMode::kMip;
         s.view.tone.gamma = 0.7f;
         s.view.tone.luminance = 1.5f;
       }},
  };
  for (const auto& c : cases) {
    core::Scene scene = base_scene(camera);
    c.set(scene);
    ASSERT_TRUE(tone_mapping_active(scene, 0)) << c.name;
    auto gpu = gpu_map(tp, scene, 0, camera);
    ASSERT_TRUE(gpu.ok()) << c.name << ": " << gpu.error().message;
    const WeightMap cpu = reference::reference_weight_map(*tp, scene, 0, camera, kView);
    ASSERT_EQ(gpu->width, kView.width);
    ASSERT_EQ(gpu->height, kView.height);
    ASSERT_EQ(gpu->weights.size(), cpu.weights.size());
    const MapDiff d = compare(*gpu, cpu);
    std::printf("%-24s mean |diff| %.5f, max %.4f, over tolerance %.4f%%, max |w - 1| %.3f\n", c.name.c_str(),
                d.mean_abs, d.max_abs, 100.0 * d.fraction_over, d.max_deviation_from_one);
    EXPECT_LE(d.fraction_over, 0.01) << c.name;
    EXPECT_LE(d.mean_abs, 0.01) << c.name;
    EXPECT_GT(d.max_deviation_from_one, 0.2) << c.name << ": the tone must change the weights somewhere";
  }
}

TEST_F(WeightMapGl, IdentityToneGivesNoMapAndUnitWeights) {
  const auto tp = make_timepoint();
  const auto camera = stroke_over_both(*tp->channels[0]).camera;
  core::Scene scene = base_scene(camera);
  EXPECT_FALSE(tone_mapping_active(scene, 0));
  // Even when asked, an identity tone renders two equal images: every weight is 1.
  auto gpu = gpu_map(tp, scene, 0, camera);
  ASSERT_TRUE(gpu.ok()) << gpu.error().message;
  for (float w : gpu->weights) ASSERT_FLOAT_EQ(w, 1.0f);
  // Only the painted channel's passes count: the other channel's tone leaves channel 0 alone.
  scene.view.channel_mix = core::ChannelMix::kComposite;
  scene.channels[1].tone.gamma = 0.3f;
  EXPECT_FALSE(tone_mapping_active(scene, 0));
  EXPECT_TRUE(tone_mapping_active(scene, 1));
  // A bad channel is an error, not a map.
  EXPECT_FALSE(gpu_map(tp, scene, 5, camera).ok());
}

TEST_F(WeightMapGl, DarkenedTubeDoesNotSeedAndTheBrightOneDoes) {
  const auto tp = make_timepoint();
  const core::Volume& channel = *tp->channels[0];
  const StrokeRequest request = stroke_over_both(channel);
  const core::Volume bright = tube_truth(kBrightX);
  const core::Volume dim = tube_truth(kDimX);
  core::Scene plain = base_scene(request.camera);
  // View gamma 0.5 squares the view image: the dim tube (c ≈ 0.4) gets weight ≈ 0.4, so its
  // weighted value ≈ 0.16 falls below τ = 0.3; the bright tube (c ≈ 0.9) stays above.
  core::Scene toned = plain;
  toned.view.tone.gamma = 0.5f;

  StrokeSpec without;
  without.channel = 0;
  without.tf = plain.channels[0];
  without.request = request;
  without.weight_scene = plain;  // identity tone: no map is rendered
  auto a = run_stroke(tp, without, 21);
  ASSERT_TRUE(a.ok()) << a.error().message;

  StrokeSpec with = without;
  with.weight_scene = toned;
  auto b = run_stroke(tp, with, 22);
  ASSERT_TRUE(b.ok()) << b.error().message;

  const std::size_t bright_plain = selected_in(*a->mask, bright);
  const std::size_t dim_plain = selected_in(*a->mask, dim);
  const std::size_t bright_toned = selected_in(*b->mask, bright);
  const std::size_t dim_toned = selected_in(*b->mask, dim);
  std::printf("selected voxels: no tone bright %zu dim %zu | view gamma 0.5 bright %zu dim %zu\n", bright_plain,
              dim_plain, bright_toned, dim_toned);
  EXPECT_GT(bright_plain, 1000u);
  EXPECT_GT(dim_plain, 1000u);  // unmodulated, the dim tube is above τ and seeds
  EXPECT_EQ(dim_toned, 0u);     // darkened by the tone mapping, it does not
  EXPECT_EQ(bright_toned, bright_plain);  // the bright tube keeps its weighted value above τ

  // GPU vs CPU: the twin's map fed to the twin's stroke gives the same mask.
  StrokeRequest twin_request = request;
  twin_request.weight_map = reference::reference_weight_map(*tp, toned, 0, request.camera, request.viewport);
  const core::Volume empty(kDims, core::DataType::kU8);
  auto twin = reference::paint_stroke(channel, toned.channels[0], twin_request, empty, 2);
  ASSERT_TRUE(twin.ok()) << twin.error().message;
  const std::size_t differ = reference::count_selection_differing(*b->mask, twin->mask);
  std::printf("GPU vs twin with the weight map: %zu of %zu voxels differ in selection\n", differ,
              channel.voxel_count());
  EXPECT_LE(differ, channel.voxel_count() / 1000);
  EXPECT_EQ(selected_in(twin->mask, dim), 0u);
}

// Issue #9 point 5: a stroke on a channel drawn in bricks (forced 16³ bricks) gets the same
// weight map as on the whole volume — render_view_image draws bricked volumes through the bricked
// path, with no whole-volume texture — so it selects the same voxels: the darkened tube does not
// seed, and without the map it would.
TEST_F(WeightMapGl, BrickedStrokesGetTheSameWeightMap) {
  render::RenderThreadOptions options;
  options.brick_size = 16;
  auto started = render::RenderThread::start(options);
  ASSERT_TRUE(started.ok()) << started.error().message;
  auto bricked = std::move(*started);
  const auto tp = make_timepoint();
  const core::Volume& channel = *tp->channels[0];
  const StrokeRequest request = stroke_over_both(channel);
  core::Scene plain = base_scene(request.camera);
  core::Scene toned = plain;
  toned.view.tone.gamma = 0.5f;
  toned.view.tone.luminance = 1.3f;

  auto whole_map = gpu_map(tp, toned, 0, request.camera);
  auto bricked_map = gpu_map(tp, toned, 0, request.camera, bricked.get());
  ASSERT_TRUE(whole_map.ok()) << whole_map.error().message;
  ASSERT_TRUE(bricked_map.ok()) << bricked_map.error().message;
  const MapDiff d = compare(*bricked_map, *whole_map);
  std::printf("bricked vs whole weight map: mean abs %.5f max abs %.4f over %.4f (max |w-1| %.3f)\n", d.mean_abs,
              d.max_abs, d.fraction_over, d.max_deviation_from_one);
  EXPECT_LE(d.mean_abs, 0.005);
  EXPECT_LE(d.fraction_over, 0.005);
  EXPECT_GT(d.max_deviation_from_one, 0.2) << "the tone must change the weights somewhere";

  StrokeSpec with;
  with.channel = 0;
  with.tf = plain.channels[0];
  with.request = request;
  with.weight_scene = toned;
  auto whole = run_stroke(tp, with, 41);
  auto strokes = run_stroke(tp, with, 42, bricked.get());
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  ASSERT_TRUE(strokes.ok()) << strokes.error().message;
  StrokeSpec without = with;
  without.weight_scene = plain;
  auto unweighted = run_stroke(tp, without, 43, bricked.get());
  ASSERT_TRUE(unweighted.ok()) << unweighted.error().message;

  const core::Volume bright = tube_truth(kBrightX);
  const core::Volume dim = tube_truth(kDimX);
  const std::size_t differ = reference::count_selection_differing(*strokes->mask, *whole->mask);
  std::printf("bricked stroke with the weight map: %zu of %zu voxels differ from the whole; dim tube %zu (without map "
              "%zu), bright %zu\n",
              differ, channel.voxel_count(), selected_in(*strokes->mask, dim), selected_in(*unweighted->mask, dim),
              selected_in(*strokes->mask, bright));
  EXPECT_LE(differ, channel.voxel_count() / 1000);
  EXPECT_EQ(selected_in(*strokes->mask, dim), 0u);
  EXPECT_GT(selected_in(*unweighted->mask, dim), 1000u) << "without the map the dim tube seeds";
  EXPECT_GT(selected_in(*strokes->mask, bright), 1000u);
  const render::RenderStats stats = bricked->stats();
  EXPECT_EQ(stats.texture_uploads, 0u) << "no whole-volume texture for the weight map";
  EXPECT_GT(stats.brick_uploads, 0u);
}

// An equalized view is drawn in bricks too (the whole path's 2D passes): the bricked weight map
// equals the whole one.
TEST_F(WeightMapGl, BrickedEqualizedViewGivesTheSameWeightMap) {
  render::RenderThreadOptions options;
  options.brick_size = 16;
  auto started = render::RenderThread::start(options);
  ASSERT_TRUE(started.ok()) << started.error().message;
  auto bricked = std::move(*started);
  const auto tp = make_timepoint();
  const StrokeRequest request = stroke_over_both(*tp->channels[0]);
  core::Scene equalized = base_scene(request.camera);
  equalized.view.tone.equalization = 0.7f;
  auto whole_map = gpu_map(tp, equalized, 0, request.camera);
  auto bricked_map = gpu_map(tp, equalized, 0, request.camera, bricked.get());
  ASSERT_TRUE(whole_map.ok()) << whole_map.error().message;
  ASSERT_TRUE(bricked_map.ok()) << bricked_map.error().message;
  const MapDiff d = compare(*bricked_map, *whole_map);
  std::printf("bricked vs whole equalized weight map: mean abs %.5f max abs %.4f over %.4f (max |w-1| %.3f)\n",
              d.mean_abs, d.max_abs, d.fraction_over, d.max_deviation_from_one);
  EXPECT_LE(d.mean_abs, 0.005);
  EXPECT_LE(d.fraction_over, 0.005);
  EXPECT_GT(d.max_deviation_from_one, 0.2) << "equalization must change the weights somewhere";
  EXPECT_EQ(bricked->stats().texture_uploads, 0u) << "no whole-volume texture for the weight map";
}

}  // namespace
}  // namespace fluocast::segment
