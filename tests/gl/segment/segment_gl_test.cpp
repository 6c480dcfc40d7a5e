// The GPU segment engine against its CPU twin (tests/reference/segment) on 64×64×32 volumes, plus
// the behaviour the session relies on: slices, cancel, undo, bad input leaving the mask unchanged.
// Tolerances: the GPU evaluates the TF and projection in float, the twin in double; both store g
// on the u16 grid and u on the u8 grid. At most 0.1% of voxels may differ by more than one u8 step,
// and at most 0.1% may differ in selection (u >= 0.5); most cases are bit-exact.
#include <cstdio>
#include <functional>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "gpu/egl_context.hpp"
#include "reference/segment/paint_reference.hpp"
#include "reference/segment/synthetic_tubes.hpp"
#include "segment/brush_engine.hpp"
#include "segment/mask_history.hpp"
#include "segment/seed_growth.hpp"

namespace fluocast::segment {
namespace {

using reference::make_tube_volume;
using reference::stroke_over_voxels;

constexpr glm::ivec3 kDims{64, 64, 32};
const Viewport kView{128, 128};

class SegmentGl : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto ctx = gpu::EglContext::create();
    ASSERT_TRUE(ctx.ok()) << ctx.error().message;
    context_ = std::move(*ctx);
    shaders_ = std::make_unique<gpu::ShaderLibrary>();
    auto engine = BrushEngine::create(*shaders_);
    ASSERT_TRUE(engine.ok()) << engine.error().message;
    engine_ = std::move(*engine);
    EngineOptions in_place;
    in_place.update = DiffusionUpdate::kInPlace;
    auto e2 = BrushEngine::create(*shaders_, in_place);
    ASSERT_TRUE(e2.ok()) << e2.error().message;
    in_place_ = std::move(*e2);
  }
  static void TearDownTestSuite() {
    in_place_.reset();
    engine_.reset();
    shaders_.reset();
    context_.reset();
  }
  void SetUp() override { ASSERT_NE(engine_, nullptr); }
  void TearDown() override { EXPECT_EQ(gpu::take_gl_error(), static_cast<GLenum>(GL_NO_ERROR)); }

  static inline std::unique_ptr<gpu::EglContext> context_;
  static inline std::unique_ptr<gpu::ShaderLibrary> shaders_;
  static inline std::unique_ptr<BrushEngine> engine_;
  static inline std::unique_ptr<BrushEngine> in_place_;
};

core::Volume empty_mask(const core::Volume& like) { return core::Volume(like.dims(), core::DataType::kU8, like.spacing_um()); }

struct GpuStroke {
  core::Result<StrokeResult> result;
  core::Volume mask;
};

// Runs one stroke on the GPU from `before`, in slices of `slice` iterations.
GpuStroke run_gpu(BrushEngine& engine, const core::Volume& channel, const core::ChannelParams& tf,
                  const StrokeRequest& request, const core::Volume& before, int slice = 16) {
  auto texture = ChannelTexture::upload(channel);
  EXPECT_TRUE(texture.ok());
  auto mask = MaskVolume::create(texture->frame());
  EXPECT_TRUE(mask.ok());
  EXPECT_TRUE(mask->upload(before).ok());
  auto job = engine.begin_stroke(*mask, *texture, tf, request);
  if (!job) return {job.error(), mask->host()};
  double last_fraction = -1.0;
  while (!job->done()) {
    auto p = job->run(slice);
    if (!p) return {p.error(), mask->host()};
    EXPECT_GT(p->fraction(), last_fraction);
    last_fraction = p->fraction();
  }
  auto result = job->finish(&channel);
  // finish() reads back only the stroke's region: the host mirror must still equal the texture.
  const core::Volume mirrored = mask->host();
  mask->read_back();
  EXPECT_EQ(reference::count_differing(mirrored, mask->host()), 0u);
  return {std::move(result), mask->host()};
}

void expect_close(const core::Volume& gpu, const core::Volume& cpu, const std::string& name) {
  const std::size_t n = gpu.voxel_count();
  const std::size_t exact = reference::count_differing(gpu, cpu, 0);
  const std::size_t off = reference::count_differing(gpu, cpu, 1);
  const std::size_t sel = reference::count_selection_differing(gpu, cpu);
  std::printf("[ %s ] voxels %zu: differ %zu, differ > 1 step %zu, selection differs %zu\n", name.c_str(), n, exact, off,
              sel);
  EXPECT_LE(double(off), 0.001 * n) << name;
  EXPECT_LE(double(sel), 0.001 * n) << name;
}

struct TwinCase {
  std::string name;
  bool sixteen_bit = false;
  glm::dvec3 spacing{1.0, 1.0, 1.0};
  core::StandardView view = core::StandardView::kTop;
  core::Projection projection = core::Projection::kOrthographic;
  double yaw = 0.0;
  double pitch = 0.0;
  BrushType type = BrushType::kSelect;
  bool prior_selection = false;  // start from a selection of tube B
  bool prior_everything = false;  // start with every voxel selected
  std::function<void(BrushSettings&)> brush;
  std::function<void(core::ChannelParams&)> tf;
  std::function<void(StrokeRequest&)> request;
};

class SegmentTwin : public SegmentGl, public ::testing::WithParamInterface<TwinCase> {};

TEST_P(SegmentTwin, GpuMatchesTheCpuTwin) {
  const TwinCase& c = GetParam();
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}, {44, 16, 5, 4, 59}}, 0.8, 0.04, 0.05, c.sixteen_bit,
                                      c.spacing);
  BrushSettings b;
  b.inner_radius_px = 8;
  b.outer_radius_px = 40;
  b.seed_threshold = 0.3;
  // Short of convergence with a soft value falloff, so g's exact values show in the result (run to
  // convergence, every g > 0 reachable from a seed ends at u = 1 and g's size would not matter).
  b.iterations = 12;
  b.scale_iterations_with_size = false;
  b.value_falloff = 0.05;
  if (c.brush) c.brush(b);
  auto stroke = stroke_over_voxels(tubes.volume, c.view, c.projection, kView, {{20, 8, 16}, {22, 32, 16}, {20, 56, 16}},
                                   b, c.type);
  if (c.yaw != 0.0 || c.pitch != 0.0) core::orbit(stroke.camera, c.yaw, c.pitch);
  if (c.request) c.request(stroke);
  core::ChannelParams tf;
  if (c.tf) c.tf(tf);
  core::Volume before = c.prior_selection ? tubes.truth[1] : empty_mask(tubes.volume);
  if (c.prior_selection) before.as<std::uint8_t>()[before.index(20, 32, 16)] = 255;
  if (c.prior_everything) std::fill(before.bytes().begin(), before.bytes().end(), std::byte{255});

  auto cpu = reference::paint_stroke(tubes.volume, tf, stroke, before, 2);
  ASSERT_TRUE(cpu.ok()) << cpu.error().message;
  auto gpu = run_gpu(*engine_, tubes.volume, tf, stroke, before);
  ASSERT_TRUE(gpu.result.ok()) << gpu.result.error().message;
  expect_close(gpu.mask, cpu->mask, c.name);
  EXPECT_GT(gpu.result->active_bricks, 0u);
  // The case must do something, or the comparison proves nothing.
  EXPECT_GT(reference::count_differing(cpu->mask, before), 50u) << c.name;
  auto stats = compute_mask_stats(gpu.mask, &tubes.volume);
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(gpu.result->stats.selected_voxels, stats->selected_voxels);
}

const TwinCase kCases[] = {
    {.name = "select_top_ortho"},
    {.name = "select_perspective_orbit", .projection = core::Projection::kPerspective, .yaw = 0.3, .pitch = 0.2},
    {.name = "select_front_view_u16_anisotropic", .sixteen_bit = true, .spacing = {0.5, 0.5, 1.5},
     .view = core::StandardView::kFront,
     .request = [](StrokeRequest& r) {
       // From the front, tube A (x = 20, z = 16) is a disk: paint over it.
       const segment::VolumeFrame f{kDims, {0.5, 0.5, 1.5}};
       const segment::ViewProjection v(r.camera, r.viewport);
       auto p = v.to_pixel(f.voxel_center({20, 32, 16}));
       r.points = {{{p->x / r.viewport.width, p->y / r.viewport.height}, 0.5}};
     }},
    {.name = "tf_window_gamma_invert_soft",
     .brush = [](BrushSettings& b) { b.seed_threshold = 0.5; },
     .tf = [](core::ChannelParams& t) {
       t.invert = true;
       t.low_threshold = 0.1;
       t.high_threshold = 0.9;
       t.soft_threshold = 0.05;
       t.gamma = 0.6f;
       t.offset_high = 0.8f;
     },
     .request = [](StrokeRequest& r) { r.brush.outer_radius_px = 12; }},
    {.name = "boundary_and_edge_stop",
     .brush = [](BrushSettings& b) {
       b.edge_falloff = 0.02;
       b.edge_threshold = 0.05;
       b.value_falloff = 0.05;
     },
     .tf = [](core::ChannelParams& t) { t.boundary_low = 0.05f; }},
    {.name = "clip_planes_and_pressure",
     .request = [](StrokeRequest& r) {
       r.clip_planes = {ClipPlane{{0, 1, 0}, 10.0}, ClipPlane{{0, 0, -1}, 4.0}};
       r.points[1].pressure = 1.0;
       r.points[2].pressure = 0.1;
     }},
    {.name = "weight_map",
     .brush = [](BrushSettings& b) { b.seed_threshold = 0.6; },
     .request = [](StrokeRequest& r) {
       WeightMap w{r.viewport.width, r.viewport.height, {}};
       for (int y = 0; y < w.height; ++y)
         for (int x = 0; x < w.width; ++x) w.weights.push_back(x < w.width / 3 ? 1.6f : 0.5f);
       r.weight_map = w;
     }},
    {.name = "append_to_prior", .type = BrushType::kAppend, .prior_selection = true},
    {.name = "diffuse_prior", .type = BrushType::kDiffuse, .prior_selection = true,
     .request = [](StrokeRequest& r) { r.brush.outer_radius_px = 120; }},
    {.name = "erase_prior", .type = BrushType::kErase, .prior_selection = true,
     .request = [](StrokeRequest& r) {
       for (auto& p : r.points) p.position.x += 0.35;  // over tube B
     }},
    {.name = "erase_everything", .type = BrushType::kErase, .prior_everything = true},
    {.name = "select_replaces_everything", .prior_everything = true},
};

INSTANTIATE_TEST_SUITE_P(Cases, SegmentTwin, ::testing::ValuesIn(kCases),
                         [](const auto& info) { return info.param.name; });

TEST_F(SegmentGl, StrokeOnOneTubeSelectsItNotTheOther) {
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}, {44, 16, 4, 4, 59}});
  BrushSettings b;
  b.inner_radius_px = 8;
  b.outer_radius_px = 60;
  b.seed_threshold = 0.3;
  const auto stroke = stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                         {{20, 6, 16}, {20, 32, 16}, {20, 58, 16}}, b);
  auto gpu = run_gpu(*engine_, tubes.volume, {}, stroke, empty_mask(tubes.volume));
  ASSERT_TRUE(gpu.result.ok());
  const double iou = reference::mask_iou(gpu.mask, tubes.truth[0]);
  std::printf("IoU with the painted tube %.4f, with the other %.4f\n", iou, reference::mask_iou(gpu.mask, tubes.truth[1]));
  EXPECT_GE(iou, 0.9);
  EXPECT_LT(reference::mask_iou(gpu.mask, tubes.truth[1]), 0.01);
  EXPECT_NEAR(gpu.result->stats.mean_intensity, 0.8, 0.05);
}

TEST_F(SegmentGl, EraserFromASecondViewRemovesTheWronglySelectedTube) {
  const auto tubes = make_tube_volume(kDims, {{32, 8, 4, 4, 59}, {32, 24, 4, 4, 59}});
  BrushSettings b;
  b.inner_radius_px = 8;
  b.outer_radius_px = 20;
  b.seed_threshold = 0.3;
  auto channel = ChannelTexture::upload(tubes.volume);
  ASSERT_TRUE(channel.ok());
  auto mask = MaskVolume::create(channel->frame());
  ASSERT_TRUE(mask.ok());
  MaskHistory history;
  auto paint = [&](const StrokeRequest& r) {
    ASSERT_TRUE(history.record(mask->host()).ok());
    auto job = engine_->begin_stroke(*mask, *channel, {}, r);
    ASSERT_TRUE(job.ok()) << job.error().message;
    while (!job->done()) ASSERT_TRUE(job->run(8).ok());
    ASSERT_TRUE(job->finish().ok());
  };
  paint(stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                           {{32, 6, 16}, {32, 58, 16}}, b));
  EXPECT_GE(reference::selected_fraction(mask->host(), tubes.truth[1]), 0.9);  // occluded tube got selected
  const core::Volume both = mask->host();
  paint(stroke_over_voxels(tubes.volume, core::StandardView::kFront, core::Projection::kOrthographic, kView,
                           {{32, 32, 24}}, b, BrushType::kErase));
  EXPECT_GE(reference::mask_iou(mask->host(), tubes.truth[0]), 0.9);
  EXPECT_LT(reference::mask_iou(mask->host(), tubes.truth[1]), 0.01);

  // Undo restores the exact previous mask, on the GPU too; redo the erase again.
  auto undone = history.undo(mask->host());
  ASSERT_TRUE(undone.ok());
  ASSERT_TRUE(mask->upload(*undone).ok());
  mask->read_back();
  EXPECT_EQ(reference::count_differing(mask->host(), both), 0u);
  auto redone = history.redo(mask->host());
  ASSERT_TRUE(redone.ok());
  ASSERT_TRUE(mask->upload(*redone).ok());
  mask->read_back();
  EXPECT_LT(reference::mask_iou(mask->host(), tubes.truth[1]), 0.01);
}

TEST_F(SegmentGl, BadInputIsAnErrorAndLeavesTheMaskUnchanged) {
  const auto tubes = make_tube_volume({32, 32, 16}, {{16, 8, 4, 2, 29}});
  auto channel = ChannelTexture::upload(tubes.volume);
  ASSERT_TRUE(channel.ok());
  auto mask = MaskVolume::create(channel->frame());
  ASSERT_TRUE(mask.ok());
  core::Volume prior = tubes.truth[0];
  ASSERT_TRUE(mask->upload(prior).ok());
  const auto good = stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                       {{16, 16, 8}});
  std::vector<std::pair<std::string, StrokeRequest>> bad;
  auto r = good;
  r.points.clear();
  bad.emplace_back("empty", r);
  r = good;
  r.points[0].pressure = std::numeric_limits<double>::quiet_NaN();
  bad.emplace_back("nan pressure", r);
  r = good;
  r.points[0].pressure = 3.0;
  bad.emplace_back("pressure > 1", r);
  r = good;
  r.points[0].position.x = std::numeric_limits<double>::infinity();
  bad.emplace_back("inf x", r);
  r = good;
  r.brush.outer_radius_px = -5;
  bad.emplace_back("negative radius", r);
  r = good;
  r.viewport = {0, 0};
  bad.emplace_back("no viewport", r);
  for (const auto& [name, req] : bad) {
    auto job = engine_->begin_stroke(*mask, *channel, {}, req);
    ASSERT_FALSE(job.ok()) << name;
    EXPECT_EQ(job.error().code, core::ErrorCode::kInvalidArgument) << name;
  }
  core::ChannelParams bad_tf;
  bad_tf.gamma = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(engine_->begin_stroke(*mask, *channel, bad_tf, good).ok());
  // Mismatched mask and channel sizes.
  auto other = MaskVolume::create(VolumeFrame{{16, 16, 16}, {1, 1, 1}});
  ASSERT_TRUE(other.ok());
  auto mismatched = engine_->begin_stroke(*other, *channel, {}, good);
  ASSERT_FALSE(mismatched.ok());
  EXPECT_NE(mismatched.error().message.find("dimensions"), std::string::npos);
  EXPECT_FALSE(mask->upload(core::Volume({8, 8, 8}, core::DataType::kU8)).ok());
  // Cancelling a started stroke also leaves the mask as it was.
  {
    auto job = engine_->begin_stroke(*mask, *channel, {}, good);
    ASSERT_TRUE(job.ok());
    ASSERT_TRUE(job->run(2).ok());
    job->cancel();
    EXPECT_FALSE(job->run(1).ok());
    EXPECT_FALSE(job->finish().ok());
  }
  mask->read_back();
  EXPECT_EQ(reference::count_differing(mask->host(), prior), 0u);
}

TEST_F(SegmentGl, OneStrokeAtATimeAndSlicesDoNotChangeTheResult) {
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}});
  BrushSettings b;
  b.seed_threshold = 0.3;
  const auto stroke = stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                         {{20, 6, 16}, {20, 58, 16}}, b);
  auto channel = ChannelTexture::upload(tubes.volume);
  ASSERT_TRUE(channel.ok());
  auto mask = MaskVolume::create(channel->frame());
  ASSERT_TRUE(mask.ok());
  {
    auto first = engine_->begin_stroke(*mask, *channel, {}, stroke);
    ASSERT_TRUE(first.ok());
    auto second = engine_->begin_stroke(*mask, *channel, {}, stroke);
    ASSERT_FALSE(second.ok());
    EXPECT_EQ(second.error().code, core::ErrorCode::kUnsupported);
    EXPECT_FALSE(first->finish().ok());  // iterations left
  }  // destroying the unfinished job frees the engine
  auto one_by_one = run_gpu(*engine_, tubes.volume, {}, stroke, empty_mask(tubes.volume), 1);
  auto all_at_once = run_gpu(*engine_, tubes.volume, {}, stroke, empty_mask(tubes.volume), kMaxIterations);
  ASSERT_TRUE(one_by_one.result.ok());
  ASSERT_TRUE(all_at_once.result.ok());
  EXPECT_EQ(reference::count_differing(one_by_one.mask, all_at_once.mask), 0u);
  EXPECT_TRUE(one_by_one.result->converged);
}

TEST_F(SegmentGl, MoreIterationsNeverShrinkTheMaskAndInPlaceIsBetweenJacobiAndTheLimit) {
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}}, 0.8, 0.04, 0.1);
  BrushSettings b;
  b.seed_threshold = 0.5;
  b.value_falloff = 0.05;
  b.outer_radius_px = 50;
  b.scale_iterations_with_size = false;
  auto stroke = stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView,
                                   {{20, 30, 16}}, b);
  core::Volume previous = empty_mask(tubes.volume);
  for (int n : {1, 2, 4, 8, 16}) {
    stroke.brush.iterations = n;
    auto jacobi = run_gpu(*engine_, tubes.volume, {}, stroke, empty_mask(tubes.volume), 3);
    auto in_place = run_gpu(*in_place_, tubes.volume, {}, stroke, empty_mask(tubes.volume), 3);
    ASSERT_TRUE(jacobi.result.ok());
    ASSERT_TRUE(in_place.result.ok());
    const auto j = jacobi.mask.as<const std::uint8_t>();
    const auto p = previous.as<const std::uint8_t>();
    const auto q = in_place.mask.as<const std::uint8_t>();
    std::size_t shrunk = 0;
    std::size_t in_place_behind = 0;
    for (std::size_t i = 0; i < j.size(); ++i) {
      shrunk += j[i] < p[i];
      in_place_behind += q[i] < j[i];
    }
    EXPECT_EQ(shrunk, 0u) << n;
    EXPECT_EQ(in_place_behind, 0u) << n;
    previous = jacobi.mask;
  }
  stroke.brush.iterations = kMaxIterations;
  auto limit = run_gpu(*engine_, tubes.volume, {}, stroke, empty_mask(tubes.volume), 64);
  ASSERT_TRUE(limit.result.ok());
  EXPECT_TRUE(limit.result->converged);
  stroke.brush.iterations = 16;
  auto in_place = run_gpu(*in_place_, tubes.volume, {}, stroke, empty_mask(tubes.volume));
  ASSERT_TRUE(in_place.result.ok());
  const auto l = limit.mask.as<const std::uint8_t>();
  const auto q = in_place.mask.as<const std::uint8_t>();
  std::size_t beyond = 0;
  for (std::size_t i = 0; i < l.size(); ++i) beyond += q[i] > l[i];
  EXPECT_EQ(beyond, 0u);
}

TEST_F(SegmentGl, SeedGrowthMatchesTheTwinAndSelectsTheSeededTube) {
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}, {44, 16, 4, 4, 59}});
  SeedGrowthRequest g;
  g.brush.seed_threshold = 0.3;
  g.brush.iterations = 80;
  g.seeds = {{20, 32, 16}, {20, 10, 16}};
  auto gpu = grow_selection_from_seeds(tubes.volume, {}, g, *shaders_);
  ASSERT_TRUE(gpu.ok()) << gpu.error().message;
  auto cpu = reference::grow_from_seeds(tubes.volume, {}, g, 2);
  ASSERT_TRUE(cpu.ok());
  auto cpu_binary = binarize_mask(cpu->mask);
  ASSERT_TRUE(cpu_binary.ok());
  expect_close(gpu->mask, *cpu_binary, "seed_growth");
  EXPECT_GE(reference::mask_iou(gpu->mask, tubes.truth[0]), 0.9);
  EXPECT_LT(reference::mask_iou(gpu->mask, tubes.truth[1]), 0.01);
  EXPECT_EQ(gpu->mask.spacing_um(), tubes.volume.spacing_um());
  g.seeds = {{64, 0, 0}};
  EXPECT_FALSE(grow_selection_from_seeds(tubes.volume, {}, g, *shaders_).ok());
}

TEST_F(SegmentGl, DegenerateVolumesMatchTheTwin) {
  std::vector<core::Volume> volumes;
  volumes.emplace_back(glm::ivec3(40, 24, 1), core::DataType::kU8);  // one slice
  for (auto& v : volumes.back().as<std::uint8_t>()) v = 180;
  volumes.emplace_back(glm::ivec3(17, 9, 5), core::DataType::kF32);  // odd sizes, NaN, Inf
  {
    auto f = volumes.back().as<float>();
    for (std::size_t i = 0; i < f.size(); ++i)
      f[i] = i % 7 == 0 ? std::numeric_limits<float>::quiet_NaN() : i % 5 == 0 ? 1e30f : float(i % 13) / 13.0f;
  }
  for (auto& v : volumes) v.compute_range();
  for (const auto& v : volumes) {
    BrushSettings b;
    b.outer_radius_px = 200;
    b.edge_falloff = 0.5;
    const auto stroke = stroke_over_voxels(v, core::StandardView::kTop, core::Projection::kPerspective, kView,
                                           {glm::dvec3(v.dims()) * 0.5 - 0.5}, b);
    auto cpu = reference::paint_stroke(v, {}, stroke, empty_mask(v), 1);
    ASSERT_TRUE(cpu.ok());
    auto gpu = run_gpu(*engine_, v, {}, stroke, empty_mask(v));
    ASSERT_TRUE(gpu.result.ok()) << gpu.result.error().message;
    expect_close(gpu.mask, cpu->mask, "degenerate");
    EXPECT_GT(gpu.result->stats.selected_voxels, 0u);
  }
}

TEST(SegmentGlLifetime, EngineAndVolumesReleaseEveryGlObject) {
  auto ctx = gpu::EglContext::create();
  ASSERT_TRUE(ctx.ok());
  const long before = gpu::live_gl_objects();
  {
    gpu::ShaderLibrary shaders;
    auto engine = BrushEngine::create(shaders);
    ASSERT_TRUE(engine.ok());
    const auto tubes = make_tube_volume({16, 16, 8}, {{8, 4, 3, 0, 15}});
    auto channel = ChannelTexture::upload(tubes.volume);
    ASSERT_TRUE(channel.ok());
    auto mask = MaskVolume::create(channel->frame());
    ASSERT_TRUE(mask.ok());
    auto job = (*engine)->begin_stroke(*mask, *channel, {},
                                       stroke_over_voxels(tubes.volume, core::StandardView::kTop,
                                                          core::Projection::kOrthographic, {32, 32}, {{8, 8, 4}}));
    ASSERT_TRUE(job.ok());
    while (!job->done()) ASSERT_TRUE(job->run(4).ok());
    ASSERT_TRUE(job->finish().ok());
  }
  EXPECT_EQ(gpu::live_gl_objects(), before);
}

}  // namespace
}  // namespace fluocast::segment

namespace fluocast::segment {
namespace {

TEST_F(SegmentGl, SettledBrickSkippingIsExactAndSkips) {
  // A front travelling along a tube from one seed: bricks behind and ahead of it settle.
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 0, 63}});
  SeedGrowthRequest g;
  g.brush.seed_threshold = 0.3;
  g.brush.iterations = 48;
  g.seeds = {{20, 0, 16}};
  EngineOptions no_skip_options;
  no_skip_options.skip_settled_bricks = false;
  auto no_skip = BrushEngine::create(*shaders_, no_skip_options);
  ASSERT_TRUE(no_skip.ok());
  auto channel = ChannelTexture::upload(tubes.volume);
  ASSERT_TRUE(channel.ok());
  std::vector<core::Volume> masks;
  std::vector<std::uint32_t> bricks_run;
  std::size_t listed = 0;
  for (BrushEngine* engine : {engine_.get(), no_skip->get()}) {
    auto mask = MaskVolume::create(channel->frame());
    ASSERT_TRUE(mask.ok());
    auto job = engine->begin_seed_growth(*mask, *channel, {}, g);
    ASSERT_TRUE(job.ok());
    while (!job->done()) {
      auto p = job->run(1);
      ASSERT_TRUE(p.ok());
      if (engine == engine_.get()) bricks_run.push_back(p->last_bricks_run);
    }
    auto r = job->finish();
    ASSERT_TRUE(r.ok());
    listed = r->active_bricks;
    masks.push_back(mask->host());
  }
  EXPECT_EQ(reference::count_differing(masks[0], masks[1]), 0u);
  ASSERT_GE(bricks_run.size(), 40u);
  std::printf("bricks listed %zu; run at iteration 1: %u, 20: %u, 40: %u\n", listed, bricks_run[0], bricks_run[19],
              bricks_run[39]);
  EXPECT_EQ(bricks_run[0], listed);
  EXPECT_LT(bricks_run[39], listed / 4);
  EXPECT_GT(reference::selected_fraction(masks[0], tubes.truth[0]), 0.6);
}

}  // namespace
}  // namespace fluocast::segment

// Real confocal data (skipped when the shared sample folder is absent): a nucleus, 16-bit.
#include <filesystem>

#include "io/open_dataset.hpp"

namespace fluocast::segment {
namespace {

TEST_F(SegmentGl, RealConfocalNucleusMatchesTheTwin) {
  const std::string path = "/work/shared/data/real/neubias/xyzc_16bit__dna_conf_wf.tif";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "real sample data not available";
  auto dataset = io::open_dataset(path);
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  auto tp = (*dataset)->timepoint(0);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  const core::Volume& confocal = *(*tp)->channels.at(0);
  // Paint across the middle of the top view with FluoRender's default brush; TF as a user would
  // set it for this stack (threshold the background away, brighten).
  core::ChannelParams tf;
  tf.low_threshold = 0.1f;
  tf.gamma = 0.8f;
  BrushSettings b;
  b.seed_threshold = 0.4;
  const glm::dvec3 c = glm::dvec3(confocal.dims()) * 0.5;
  const auto stroke = stroke_over_voxels(confocal, core::StandardView::kTop, core::Projection::kPerspective, {256, 256},
                                         {c - glm::dvec3(10, 0, 0), c + glm::dvec3(10, 0, 0)}, b);
  const core::Volume empty = empty_mask(confocal);
  auto cpu = reference::paint_stroke(confocal, tf, stroke, empty, 2);
  ASSERT_TRUE(cpu.ok());
  auto gpu = run_gpu(*engine_, confocal, tf, stroke, empty);
  ASSERT_TRUE(gpu.result.ok()) << gpu.result.error().message;
  expect_close(gpu.mask, cpu->mask, "real_nucleus");
  std::printf("real nucleus: %zu voxels selected (%.1f µm³), %d iterations, converged %d\n",
              gpu.result->stats.selected_voxels, gpu.result->stats.selected_volume_um3, gpu.result->iterations,
              gpu.result->converged ? 1 : 0);
  EXPECT_GT(gpu.result->stats.selected_voxels, 1000u);
}

}  // namespace
}  // namespace fluocast::segment

namespace fluocast::segment {
namespace {

void expect_same_stats(const MaskStats& a, const MaskStats& b, const std::string& what) {
  EXPECT_EQ(a.selected_voxels, b.selected_voxels) << what;
  EXPECT_NEAR(a.mask_sum, b.mask_sum, 1e-9) << what;
  EXPECT_NEAR(a.selected_volume_um3, b.selected_volume_um3, 1e-9) << what;
  EXPECT_NEAR(a.mean_intensity, b.mean_intensity, 1e-9) << what;
  if (!b.empty()) {
    EXPECT_EQ(a.bbox_lo, b.bbox_lo) << what;
    EXPECT_EQ(a.bbox_hi, b.bbox_hi) << what;
  }
}

TEST_F(SegmentGl, IncrementalStatisticsMatchAFullRecountOverAStrokeSequence) {
  const auto tubes = make_tube_volume(kDims, {{20, 16, 4, 4, 59}, {44, 16, 4, 4, 59}}, 0.8, 0.04, 0.05, false,
                                      {0.5, 0.5, 1.5});
  auto channel = ChannelTexture::upload(tubes.volume);
  ASSERT_TRUE(channel.ok());
  auto mask = MaskVolume::create(channel->frame());
  ASSERT_TRUE(mask.ok());
  BrushSettings b;
  b.seed_threshold = 0.3;
  b.outer_radius_px = 20;
  const auto top = [&](std::vector<glm::dvec3> at, BrushType type) {
    return stroke_over_voxels(tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, kView, at, b, type);
  };
  const std::vector<std::pair<std::string, StrokeRequest>> strokes = {
      {"select A", top({{20, 10, 16}, {20, 30, 16}}, BrushType::kSelect)},
      {"append B", top({{44, 20, 16}, {44, 40, 16}}, BrushType::kAppend)},
      {"diffuse A", top({{20, 30, 16}, {20, 58, 16}}, BrushType::kDiffuse)},
      {"append B without channel", top({{44, 40, 16}, {44, 58, 16}}, BrushType::kAppend)},
      {"erase part of A", top({{20, 12, 16}}, BrushType::kErase)},
      {"select B again", top({{44, 30, 16}}, BrushType::kSelect)},
  };
  for (const auto& [name, stroke] : strokes) {
    const bool with_channel = name.find("without") == std::string::npos;
    const core::Volume before = mask->host();
    auto job = engine_->begin_stroke(*mask, *channel, {}, stroke);
    ASSERT_TRUE(job.ok()) << name;
    while (!job->done()) ASSERT_TRUE(job->run(8).ok());
    auto r = job->finish(with_channel ? &tubes.volume : nullptr);
    ASSERT_TRUE(r.ok()) << name;
    auto full = compute_mask_stats(mask->host(), with_channel ? &tubes.volume : nullptr);
    ASSERT_TRUE(full.ok());
    expect_same_stats(r->stats, *full, name);
    auto changed = count_changed_voxels(before, mask->host());
    ASSERT_TRUE(changed.ok());
    EXPECT_EQ(r->changed_voxels, *changed) << name;
    EXPECT_GT(r->changed_voxels, 0u) << name;
  }
  // Checked once at the end: read_back() drops the cached sums the strokes above build on.
  const core::Volume mirrored = mask->host();
  mask->read_back();
  EXPECT_EQ(reference::count_differing(mirrored, mask->host()), 0u);
}

}  // namespace
}  // namespace fluocast::segment
