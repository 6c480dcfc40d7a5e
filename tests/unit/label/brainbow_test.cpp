#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "label/brainbow.hpp"
#include "label/components.hpp"
#include "reference_label.hpp"
#include "synthetic_cells.hpp"

namespace fluocast::label {
namespace {

std::vector<float> random_intensity(glm::ivec3 d, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> v(LabelVolume::voxel_count_of(d));
  for (auto& x : v) x = u(rng);
  return v;
}

core::Volume volume_from(const std::vector<float>& v, glm::ivec3 d) {
  core::Volume vol(d, core::DataType::kF32);
  std::copy(v.begin(), v.end(), vol.as<float>().begin());
  vol.compute_range();
  return vol;
}

BrainbowParams one_pass(MeasureKind kind, int iterations, float sigma = 0.5f, std::uint64_t size_limit = 0) {
  BrainbowParams p;
  p.seed = 3;
  p.foreground_threshold = 0.1f;
  MergePass pass;
  pass.measure.kind = kind;
  pass.measure.sigma = sigma;
  pass.iterations = iterations;
  pass.size_limit = size_limit;
  p.passes = {pass};
  return p;
}

TEST(Measure, MatchesDoublePrecisionTwin) {
  const glm::ivec3 d{11, 9, 5};
  const auto v = random_intensity(d, 1);
  for (MeasureKind kind : {MeasureKind::kGradient, MeasureKind::kCell, MeasureKind::kConstant}) {
    MeasureParams p;
    p.kind = kind;
    p.sigma = 0.3f;
    auto m = compute_measure(v, d, p);
    ASSERT_TRUE(m.ok());
    const auto ref = reference::measure(v, d, p);
    for (std::size_t i = 0; i < v.size(); ++i) {
      ASSERT_NEAR((*m)[i], ref[i], 1e-5) << "voxel " << i;
      ASSERT_GE((*m)[i], 0.0f);
      ASSERT_LE((*m)[i], 1.0f);
    }
  }
}

TEST(Measure, CellStencilIsTheAnisotropicEllipsoid) {
  const auto s = cell_stencil();
  EXPECT_EQ(s.size(), 39u);  // 21 voxels in the centre plane, 9 above, 9 below
  int centre_plane = 0;
  for (auto o : s) {
    EXPECT_LE(std::abs(o.x), 2);
    EXPECT_LE(std::abs(o.z), 1);
    centre_plane += o.z == 0;
  }
  EXPECT_EQ(centre_plane, 21);
}

TEST(Measure, StableOnConstantAndExtremeInputs) {
  const glm::ivec3 d{6, 5, 1};
  for (float value : {0.0f, 1.0f, 0.5f}) {
    std::vector<float> v(30, value);
    MeasureParams p;
    p.kind = MeasureKind::kCell;
    p.cell.k1 = 1e-6f;  // extreme falloff: underflows to 0 but never NaN
    auto m = compute_measure(v, d, p);
    ASSERT_TRUE(m.ok());
    for (float x : *m) {
      ASSERT_TRUE(std::isfinite(x));
      ASSERT_GE(x, 0.0f);
      ASSERT_LE(x, 1.0f);
    }
  }
}

TEST(Measure, RejectsBadParameters) {
  const glm::ivec3 d{2, 2, 2};
  std::vector<float> v(8, 0.5f);
  MeasureParams p;
  p.sigma = 0.0f;
  EXPECT_EQ(compute_measure(v, d, p).error().code, core::ErrorCode::kInvalidArgument);
  p.sigma = std::nanf("");
  EXPECT_FALSE(compute_measure(v, d, p).ok());
  p = {};
  p.kind = MeasureKind::kCell;
  p.cell.k4 = -1.0f;
  EXPECT_NE(compute_measure(v, d, p).error().message.find("k4"), std::string::npos);
  p = {};
  EXPECT_FALSE(compute_measure(std::vector<float>(7, 0.0f), d, p).ok());
}

TEST(Merge, IterationMatchesReferenceTwinExactly) {
  const glm::ivec3 d{13, 10, 6};
  const auto v = random_intensity(d, 2);
  auto grid = ShuffleGrid::create(d);
  ASSERT_TRUE(grid.ok());
  auto ids = initial_ids(v, d, {1, 1, 1}, 0.2f);
  ASSERT_TRUE(ids.ok());
  MeasureParams mp;
  mp.sigma = 0.4f;
  const auto m = compute_measure(v, d, mp).value();
  LabelVolume engine = *ids, next;
  LabelVolume twin = *ids;
  for (std::uint32_t it = 0; it < 12; ++it) {
    const std::uint64_t limit = it < 6 ? 0 : 5;  // second half under a size constraint, recounted
    if (limit) mark_large_ids(engine, *grid, limit);
    merge_iteration(engine, next, m, 9, it);
    std::swap(engine, next);
    strip_large_marks(engine);
    twin = reference::merge_iteration(twin, m, reference::id_sizes(twin), limit, 9, it);
    ASSERT_EQ(engine.ids, twin.ids) << "iteration " << it;
  }
}

TEST(Brainbow, SameSeedSameResultOtherSeedDiffers) {
  const glm::ivec3 d{20, 16, 6};
  const auto vol = volume_from(random_intensity(d, 4), d);
  auto p = one_pass(MeasureKind::kGradient, 8, 0.3f);
  auto a = run_brainbow_cpu(vol, p);
  auto b = run_brainbow_cpu(vol, p);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->ids, b->ids);
  p.seed = 4;
  auto c = run_brainbow_cpu(vol, p);
  EXPECT_NE(a->ids, c->ids);
}

TEST(Brainbow, SlicedStepsEqualOneRunAndProgressIsMonotone) {
  const glm::ivec3 d{12, 12, 4};
  const auto vol = volume_from(random_intensity(d, 5), d);
  BrainbowParams p = one_pass(MeasureKind::kGradient, 9, 0.5f);
  MergePass second = p.passes[0];
  second.iterations = 0;  // empty passes are skipped
  MergePass third = p.passes[0];
  third.iterations = 5;
  third.size_limit = 4;
  p.passes = {p.passes[0], second, third};
  auto whole = run_brainbow_cpu(vol, p, {}, 1000);
  auto job = BrainbowCpu::create(vol, p);
  ASSERT_TRUE(whole.ok() && job.ok());
  double last = -1.0;
  JobProgress progress;
  do {
    progress = job->step(4);
    EXPECT_GT(progress.fraction(), last);
    last = progress.fraction();
  } while (!progress.finished);
  EXPECT_EQ(progress.iterations_done, 14);
  EXPECT_DOUBLE_EQ(progress.fraction(), 1.0);
  EXPECT_EQ(job->labels().ids, whole->ids);
  for (auto id : whole->ids) EXPECT_EQ(id & kLargeIdMark, 0u);
}

TEST(Brainbow, CancelReturnsCancelled) {
  const glm::ivec3 d{8, 8, 8};
  const auto vol = volume_from(random_intensity(d, 6), d);
  int calls = 0;
  auto r = run_brainbow_cpu(vol, one_pass(MeasureKind::kGradient, 50), [&](const JobProgress&) { return ++calls < 2; }, 5);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, core::ErrorCode::kCancelled);
  EXPECT_EQ(calls, 2);
}

TEST(Brainbow, DegenerateVolumes) {
  // One voxel: ID 1 (N = 1), nothing to merge with.
  {
    core::Volume one({1, 1, 1}, core::DataType::kU8);
    one.as<std::uint8_t>()[0] = 200;
    auto r = run_brainbow_cpu(one, one_pass(MeasureKind::kConstant, 3));
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->ids, std::vector<std::uint32_t>{1u});
  }
  // All foreground, constant: M = 1 everywhere, so the largest ID (N) takes the whole volume.
  {
    core::Volume full({9, 5, 3}, core::DataType::kU16);
    for (auto& x : full.as<std::uint16_t>()) x = 4000;
    full.compute_range();
    auto r = run_brainbow_cpu(full, one_pass(MeasureKind::kGradient, 12));
    ASSERT_TRUE(r.ok());
    const std::set<std::uint32_t> distinct(r->ids.begin(), r->ids.end());
    EXPECT_EQ(distinct.size(), 1u);
    EXPECT_EQ(*distinct.begin(), ShuffleGrid::create({9, 5, 3})->id_count());
  }
  // All background: nothing gets an ID.
  {
    core::Volume empty({7, 7, 2}, core::DataType::kU8);
    auto r = run_brainbow_cpu(empty, one_pass(MeasureKind::kCell, 4));
    ASSERT_TRUE(r.ok());
    for (auto id : r->ids) ASSERT_EQ(id, 0u);
  }
  // One slice (z = 1) and float data with NaN/Inf: finite output, background where not finite.
  {
    core::Volume slice({10, 8, 1}, core::DataType::kF32);
    auto f = slice.as<float>();
    for (std::size_t i = 0; i < f.size(); ++i) f[i] = float(i % 7) + 1.0f;
    f[3] = std::nanf("");
    f[5] = INFINITY;
    slice.compute_range();
    auto r = run_brainbow_cpu(slice, one_pass(MeasureKind::kCell, 6));
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->ids[3], 0u);
    EXPECT_EQ(r->ids[5], 0u);
  }
}

TEST(Brainbow, RejectsBadInput) {
  core::Volume vol({4, 4, 4}, core::DataType::kU8);
  auto p = one_pass(MeasureKind::kGradient, 5);
  p.passes[0].iterations = -1;
  EXPECT_EQ(run_brainbow_cpu(vol, p).error().code, core::ErrorCode::kInvalidArgument);
  p = one_pass(MeasureKind::kGradient, 5);
  p.foreground_threshold = 1.5f;
  EXPECT_FALSE(run_brainbow_cpu(vol, p).ok());
  p = one_pass(MeasureKind::kGradient, 5, -0.5f);
  auto r = run_brainbow_cpu(vol, p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("pass 1"), std::string::npos);
  p.passes.clear();
  EXPECT_FALSE(run_brainbow_cpu(vol, p).ok());
  EXPECT_FALSE(run_brainbow_cpu(core::Volume{}, one_pass(MeasureKind::kGradient, 1)).ok());
}

TEST(Brainbow, RandomAndExtremeParametersKeepInvariants) {
  // Whatever the parameters: background stays background, foreground keeps an ID, every ID is one
  // of the initial IDs, and without a size constraint no voxel's ID ever decreases.
  std::mt19937 rng(99);
  std::uniform_real_distribution<float> log_k(-6.0f, 3.0f);
  const glm::ivec3 d{14, 11, 5};
  const auto v = random_intensity(d, 12);
  const auto grid = ShuffleGrid::create(d).value();
  for (int trial = 0; trial < 20; ++trial) {
    MeasureParams mp;
    mp.kind = trial % 2 ? MeasureKind::kCell : MeasureKind::kGradient;
    mp.sigma = std::pow(10.0f, log_k(rng));
    mp.cell = {std::pow(10.0f, log_k(rng) / 3), std::pow(10.0f, log_k(rng)), std::pow(10.0f, log_k(rng)),
               std::pow(10.0f, log_k(rng)) - 1.0f, std::pow(10.0f, log_k(rng)), std::pow(10.0f, log_k(rng))};
    auto m = compute_measure(v, d, mp);
    ASSERT_TRUE(m.ok()) << m.error().message;
    for (float x : *m) ASSERT_TRUE(std::isfinite(x) && x >= 0.0f && x <= 1.0f);
    const LabelVolume start = initial_ids(v, d, {1, 1, 1}, 0.3f).value();
    const std::set<std::uint32_t> initial(start.ids.begin(), start.ids.end());
    const std::uint64_t limit = trial % 3 == 0 ? 4 : 0;
    LabelVolume ids = start, next;
    for (std::uint32_t it = 0; it < 6; ++it) {
      if (limit) mark_large_ids(ids, grid, limit);
      merge_iteration(ids, next, *m, trial, it);
      strip_large_marks(ids);
      strip_large_marks(next);
      for (std::size_t i = 0; i < ids.ids.size(); ++i) {
        ASSERT_EQ(next.ids[i] == 0, start.ids[i] == 0);
        ASSERT_TRUE(initial.contains(next.ids[i]));
        if (limit == 0) {
          ASSERT_GE(next.ids[i], ids.ids[i]);
        }
      }
      std::swap(ids, next);
    }
  }
}

TEST(Brainbow, TouchingCellsMatchGroundTruth) {
  for (std::uint32_t seed : {3u, 11u}) {
    auto scene = reference::make_touching_cells({48, 48, 16}, 4, 4, 1, seed);
    scene.noise_amplitude = 0.04;
    const auto rendered = reference::render_cells(scene);
    BrainbowParams p;
    p.seed = seed;
    p.passes = reference::cell_scene_passes();
    auto labels = run_brainbow_cpu(rendered.volume, p);
    ASSERT_TRUE(labels.ok());
    const auto m = reference::match_to_truth(*labels, rendered.truth);
    EXPECT_EQ(m.truth_count, 16u);
    EXPECT_LE(std::abs(double(m.label_count) - 16.0), 1.6) << "labels " << m.label_count;
    EXPECT_EQ(m.cells_above_08, 16u) << "min IoU " << m.min_iou << " mean " << m.mean_iou;
  }
}

TEST(Brainbow, SizeConstraintSeparatesTwoTouchingCellsThatHighSigmaFuses) {
  // Thesis Fig. 5.6 with eq. 5.1: one pass at high σ fuses the pair; low σ then high σ with a size
  // constraint keeps them apart.
  auto scene = reference::make_touching_cells({32, 16, 12}, 2, 1, 1, 5);
  const auto rendered = reference::render_cells(scene);
  BrainbowParams fused = one_pass(MeasureKind::kGradient, 120, 1.0f);
  auto a = run_brainbow_cpu(rendered.volume, fused);
  ASSERT_TRUE(a.ok());
  const auto ma = reference::match_to_truth(*a, rendered.truth);
  EXPECT_EQ(ma.label_count, 1u);

  BrainbowParams two_pass = one_pass(MeasureKind::kGradient, 60, 0.05f);
  MergePass second = two_pass.passes[0];
  second.measure.sigma = 1.0f;
  second.iterations = 120;
  second.size_limit = 60;
  two_pass.passes.push_back(second);
  auto b = run_brainbow_cpu(rendered.volume, two_pass);
  ASSERT_TRUE(b.ok());
  const auto mb = reference::match_to_truth(*b, rendered.truth);
  EXPECT_EQ(mb.label_count, 2u);
  EXPECT_EQ(mb.cells_above_08, 2u) << "min IoU " << mb.min_iou;
}

}  // namespace
}  // namespace fluocast::label
