// The GL compute jobs of server/label against the CPU engine: initial IDs, merge iterations and
// size counts bit-exact when both sides use the same measure; the measure itself within 1e-5
// (GPU exp/fma rounding); full runs agree on ≥ 99.9% of voxels and meet the same ground truth;
// connected components identical to union-find.
#include <random>

#include <gtest/gtest.h>

#include "gpu/egl_context.hpp"
#include "label/brainbow.hpp"
#include "label/components.hpp"
#include "label/gpu_label_job.hpp"
#include "reference_label.hpp"
#include "synthetic_cells.hpp"

namespace fluocast::label {
namespace {

class LabelGl : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto ctx = gpu::EglContext::create();
    ASSERT_TRUE(ctx.ok()) << ctx.error().message;
    context_ = std::move(*ctx);
    shaders_ = std::make_unique<gpu::ShaderLibrary>();
  }
  static void TearDownTestSuite() {
    shaders_.reset();
    context_.reset();
  }
  void SetUp() override {
    ASSERT_NE(context_, nullptr);
    live_before_ = gpu::live_gl_objects(gpu::GlKind::kTexture) + gpu::live_gl_objects(gpu::GlKind::kBuffer);
  }
  void TearDown() override {
    EXPECT_EQ(gpu::take_gl_error(), static_cast<GLenum>(GL_NO_ERROR));
    EXPECT_EQ(gpu::live_gl_objects(gpu::GlKind::kTexture) + gpu::live_gl_objects(gpu::GlKind::kBuffer), live_before_)
        << "textures or buffers leaked";
  }

  static inline std::unique_ptr<gpu::EglContext> context_;
  static inline std::unique_ptr<gpu::ShaderLibrary> shaders_;
  long live_before_ = 0;
};

reference::Rendered small_cells(glm::ivec3 dims, int nx, int ny, std::uint32_t seed, double noise) {
  auto scene = reference::make_touching_cells(dims, nx, ny, 1, seed);
  scene.noise_amplitude = noise;
  return reference::render_cells(scene);
}

TEST_F(LabelGl, InitialIdsMergeAndSizeCountsMatchCpuExactly) {
  const auto cells = small_cells({37, 29, 11}, 3, 2, 4, 0.05);
  BrainbowParams p;
  p.seed = 77;
  MergePass first;
  first.measure.kind = MeasureKind::kGradient;
  first.measure.sigma = 0.3f;
  first.iterations = 10;
  MergePass second;
  second.measure.kind = MeasureKind::kCell;
  second.measure.cell.k1 = 0.5f;
  second.iterations = 10;
  second.size_limit = 25;
  MergePass third = second;  // recounting variant
  third.size_recount_interval = 3;
  third.iterations = 7;
  MergePass fourth = first;  // an unconstrained pass after constrained ones: marks must be gone
  fourth.iterations = 4;
  p.passes = {first, second, third, fourth};

  auto job = GpuLabelJob::create_brainbow(*shaders_, cells.volume, p);
  ASSERT_TRUE(job.ok()) << job.error().message;
  const auto intensity = normalized_intensity(cells.volume).value();
  const auto grid = ShuffleGrid::create(cells.volume.dims()).value();
  LabelVolume cpu = initial_ids(intensity, cells.volume.dims(), cells.volume.spacing_um(), p.foreground_threshold).value();
  ASSERT_EQ(job->read_labels()->ids, cpu.ids) << "initial IDs";

  LabelVolume next;
  std::uint32_t iteration = 0;
  for (std::size_t pass = 0; pass < p.passes.size(); ++pass) {
    ASSERT_TRUE(job->step(1).ok());
    const auto measure = job->read_measure().value();
    ASSERT_EQ(measure.size(), cpu.ids.size());
    const auto cpu_measure = compute_measure(intensity, cpu.dims, p.passes[pass].measure).value();
    float worst = 0.0f;
    for (std::size_t i = 0; i < measure.size(); ++i) worst = std::max(worst, std::abs(measure[i] - cpu_measure[i]));
    EXPECT_LT(worst, 1e-5f) << "pass " << pass << " measure";
    const std::uint64_t limit = p.passes[pass].size_limit;
    const int interval = p.passes[pass].size_recount_interval;
    auto stripped = [](LabelVolume l) {
      strip_large_marks(l);
      return l.ids;
    };
    for (int i = 0; i < p.passes[pass].iterations; ++i) {
      // The engine's schedule: sizes at the pass start, then every `interval` iterations.
      if (limit && (i == 0 || (interval > 0 && i % interval == 0))) mark_large_ids(cpu, grid, limit);
      merge_iteration(cpu, next, measure, p.seed, iteration++);
      std::swap(cpu, next);
      if (i == 0) {
        ASSERT_EQ(job->read_labels()->ids, stripped(cpu)) << "first iteration of pass " << pass;
        ASSERT_TRUE(job->step(p.passes[pass].iterations - 1).ok());
      }
    }
    strip_large_marks(cpu);
    ASSERT_EQ(job->read_labels()->ids, cpu.ids) << "end of pass " << pass;
  }
  EXPECT_TRUE(job->progress().finished);
}

TEST_F(LabelGl, FullRunAgreesWithCpuAndGroundTruth) {
  const auto cells = small_cells({48, 48, 16}, 4, 4, 3, 0.04);
  BrainbowParams p;
  p.seed = 3;
  p.passes = reference::cell_scene_passes();
  auto job = GpuLabelJob::create_brainbow(*shaders_, cells.volume, p);
  ASSERT_TRUE(job.ok()) << job.error().message;
  JobProgress progress;
  int slices = 0;
  do {
    auto r = job->step(25);  // slices, as the render thread would interleave them with frames
    ASSERT_TRUE(r.ok()) << r.error().message;
    progress = *r;
    ++slices;
  } while (!progress.finished);
  EXPECT_EQ(slices, 7);
  const auto gpu_labels = job->read_labels().value();
  const auto cpu_labels = run_brainbow_cpu(cells.volume, p).value();
  std::size_t same = 0;
  for (std::size_t i = 0; i < gpu_labels.ids.size(); ++i) same += gpu_labels.ids[i] == cpu_labels.ids[i];
  EXPECT_GE(double(same) / gpu_labels.ids.size(), 0.999);
  const auto m = reference::match_to_truth(gpu_labels, cells.truth);
  EXPECT_EQ(m.cells_above_08, 16u) << "min IoU " << m.min_iou;
  EXPECT_LE(std::abs(double(m.label_count) - 16.0), 1.6);
}

TEST_F(LabelGl, ConnectedComponentsEqualUnionFind) {
  std::mt19937 rng(5);
  std::bernoulli_distribution on(0.33);
  LabelVolume mask({29, 23, 9}, {1, 1, 1});
  for (auto& id : mask.ids) id = on(rng) ? 1u : 0u;
  int iterations = 0;
  auto gpu_cc = gpu_connected_components(*shaders_, mask, &iterations);
  ASSERT_TRUE(gpu_cc.ok()) << gpu_cc.error().message;
  EXPECT_EQ(gpu_cc->ids, connected_components(mask, Connectivity::k26)->ids);
  EXPECT_EQ(gpu_cc->ids, reference::union_find_components(mask).ids);
  EXPECT_GT(iterations, 0);
}

TEST_F(LabelGl, DegenerateMasks) {
  for (glm::ivec3 d : {glm::ivec3{1, 1, 1}, glm::ivec3{16, 12, 1}, glm::ivec3{5, 7, 3}}) {
    for (int fill = 0; fill < 2; ++fill) {
      LabelVolume mask(d, {1, 1, 1});
      for (auto& id : mask.ids) id = static_cast<std::uint32_t>(fill);
      auto cc = gpu_connected_components(*shaders_, mask);
      ASSERT_TRUE(cc.ok()) << cc.error().message;
      EXPECT_EQ(cc->ids, connected_components(mask, Connectivity::k26)->ids);
    }
  }
}

TEST_F(LabelGl, BrainbowOnDegenerateVolumesEqualsCpu) {
  BrainbowParams p;
  p.seed = 8;
  p.passes = reference::cell_scene_passes();
  for (auto& pass : p.passes) pass.iterations = 6;
  std::vector<core::Volume> volumes;
  volumes.emplace_back(glm::ivec3{1, 1, 1}, core::DataType::kU8);
  volumes.back().as<std::uint8_t>()[0] = 255;
  volumes.emplace_back(glm::ivec3{19, 13, 1}, core::DataType::kU16);  // one slice, all foreground
  for (auto& v : volumes.back().as<std::uint16_t>()) v = 3000;
  volumes.emplace_back(glm::ivec3{9, 9, 9}, core::DataType::kU8);  // all background
  for (auto& v : volumes) {
    v.compute_range();
    auto job = GpuLabelJob::create_brainbow(*shaders_, v, p);
    ASSERT_TRUE(job.ok()) << job.error().message;
    while (!job->step(100)->finished) {
    }
    EXPECT_EQ(job->read_labels()->ids, run_brainbow_cpu(v, p)->ids) << "dims " << v.dims().x << "x" << v.dims().y;
  }
}

TEST_F(LabelGl, BadInputIsAnError) {
  BrainbowParams p;
  p.passes = reference::cell_scene_passes();
  EXPECT_FALSE(GpuLabelJob::create_brainbow(*shaders_, core::Volume{}, p).ok());
  core::Volume v({4, 4, 4}, core::DataType::kU8);
  p.passes[0].measure.cell.k2 = 0.0f;
  auto bad = GpuLabelJob::create_brainbow(*shaders_, v, p);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, core::ErrorCode::kInvalidArgument);
  LabelVolume broken({3, 3, 3}, {1, 1, 1});
  broken.ids.resize(5);
  EXPECT_FALSE(GpuLabelJob::create_components(*shaders_, broken).ok());
  // A spiral-like worst case is bounded: a too-small iteration limit reports non-convergence.
  LabelVolume line({64, 1, 1}, {1, 1, 1});
  for (auto& id : line.ids) id = 1;
  auto job = GpuLabelJob::create_components(*shaders_, line, 8);
  ASSERT_TRUE(job.ok());
  auto r = job->step(100);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, core::ErrorCode::kResourceExhausted);
}

}  // namespace
}  // namespace fluocast::label
