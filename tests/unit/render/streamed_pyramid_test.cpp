// Streamed channels (issue #9 p1, p2): the coarse range grid kept at open gives every brick a
// conservative range before any is read, and the pyramid built box by box from a channel's
// source equals the in-memory pyramid voxel for voxel, keeps only the levels that fit its bound,
// reads boxes aligned to the levels' blocks and stops when its timepoint is dropped.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <random>
#include <thread>

#include "core/camera.hpp"
#include "core/value_range_grid.hpp"
#include "io/source_survey.hpp"
#include "render/brick_layout.hpp"
#include "render/level_pyramid.hpp"
#include "render/streamed_brick_ranges.hpp"
#include "render/streamed_pyramid.hpp"

namespace fluocast::render {
namespace {

// Reads boxes out of a dense volume, recording them (and optionally slowing each read down).
class DenseSource final : public core::VoxelSource {
 public:
  explicit DenseSource(std::shared_ptr<const core::Volume> dense, std::chrono::microseconds delay = {})
      : dense_(std::move(dense)), delay_(delay) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    if (delay_.count() > 0) std::this_thread::sleep_for(delay_);
    {
      std::lock_guard lock(mutex_);
      origins.push_back(origin);
      largest = std::max(largest, out.size());
    }
    if (fail) return core::make_error(core::ErrorCode::kCorruptData, "chunk 0.0.0 is truncated");
    return dense_->read_box(origin, size, out);
  }
  mutable std::mutex mutex_;
  mutable std::vector<glm::ivec3> origins;
  mutable std::size_t largest = 0;
  std::atomic<bool> fail{false};

 private:
  std::shared_ptr<const core::Volume> dense_;
  std::chrono::microseconds delay_;
};

std::shared_ptr<core::Volume> random_volume(glm::ivec3 dims, core::DataType type, glm::dvec3 spacing, unsigned seed = 7) {
  auto v = std::make_shared<core::Volume>(dims, type, spacing);
  std::mt19937 rng(seed);
  for (std::size_t i = 0; i < v->voxel_count(); ++i) {
    switch (type) {
      case core::DataType::kU8: v->as<std::uint8_t>()[i] = static_cast<std::uint8_t>(rng() % 256); break;
      case core::DataType::kU16: v->as<std::uint16_t>()[i] = static_cast<std::uint16_t>(rng() % 4096); break;
      case core::DataType::kF32: v->as<float>()[i] = static_cast<float>(rng() % 1000) / 7.0f; break;
    }
  }
  if (type == core::DataType::kF32) {  // non-finite voxels carry no signal in the averages
    v->as<float>()[5] = std::numeric_limits<float>::quiet_NaN();
    v->as<float>()[77] = std::numeric_limits<float>::infinity();
  }
  v->compute_range();
  return v;
}

// A streamed copy of `dense` over `source`, reporting `granule` as its cheap read box.
std::shared_ptr<core::Volume> streamed_copy(const core::Volume& dense, std::shared_ptr<const core::VoxelSource> source,
                                            glm::ivec3 granule, std::shared_ptr<const core::ValueRangeGrid> grid = nullptr) {
  auto surveyed = std::make_shared<core::SurveyedSource>(std::move(source), granule, std::move(grid));
  auto v = std::make_shared<core::Volume>(core::Volume::streamed(dense.dims(), dense.type(), dense.spacing_um(), surveyed));
  v->set_range(dense.min_value(), dense.max_value());
  return v;
}

std::shared_ptr<core::Timepoint> timepoint_of(std::vector<std::shared_ptr<core::Volume>> channels) {
  auto tp = std::make_shared<core::Timepoint>();
  for (auto& c : channels) tp->channels.push_back(std::move(c));
  return tp;
}

void expect_same_voxels(const core::Volume& a, const core::Volume& b) {
  ASSERT_EQ(a.dims(), b.dims());
  ASSERT_EQ(a.type(), b.type());
  EXPECT_EQ(a.spacing_um(), b.spacing_um());
  EXPECT_EQ(a.min_value(), b.min_value());
  EXPECT_EQ(a.max_value(), b.max_value());
  EXPECT_EQ(std::memcmp(a.bytes().data(), b.bytes().data(), a.byte_size()), 0);
}

TEST(StreamedPyramid, LevelsEqualTheInMemoryPyramidAndOnlyThoseThatFitAreKept) {
  const glm::ivec3 dims(67, 45, 21);  // odd sizes: blocks clipped at the far border
  const glm::dvec3 spacing(0.4, 0.4, 1.2);  // anisotropic: z is halved only from level 2 on
  for (core::DataType type : {core::DataType::kU8, core::DataType::kU16, core::DataType::kF32}) {
    SCOPED_TRACE(core::data_type_name(type));
    auto a = random_volume(dims, type, spacing, 7), b = random_volume(dims, type, spacing, 8);
    auto dense = timepoint_of({a, b});
    auto memory = build_pyramid(dense, 8);
    ASSERT_GE(memory->levels.size(), 4u);
    const std::size_t bpv = core::bytes_per_voxel(type);
    const auto level_bytes = [&](std::size_t l) { return memory->levels[l]->channels[0]->voxel_count() * bpv * 2; };
    std::size_t from2 = 0;
    for (std::size_t l = 2; l < memory->levels.size(); ++l) from2 += level_bytes(l);

    for (const std::size_t bound : {std::size_t{1} << 30, from2, std::size_t{16}}) {
      SCOPED_TRACE(bound);
      auto sa = std::make_shared<DenseSource>(a), sb = std::make_shared<DenseSource>(b);
      auto streamed = timepoint_of({streamed_copy(*a, sa, {8, 8, 4}), streamed_copy(*b, sb, {8, 8, 4})});
      StreamedPyramidOptions options;
      options.kept_bytes = bound;
      options.box_bytes = 2048;  // many small boxes
      options.min_side = 8;
      StreamedPyramidStats stats;
      int published = 0;
      auto built = build_streamed_pyramid(*streamed, options, {}, &stats, [&](const LevelPyramid& so_far) {
        EXPECT_FALSE(so_far.complete);
        ++published;
      });
      ASSERT_TRUE(built.ok()) << built.error().message;
      const LevelPyramid& p = *built.value();
      EXPECT_EQ(p.levels.front(), nullptr) << "the base stays the caller's";
      if (bound == 16) {
        EXPECT_EQ(p.levels.size(), 1u) << "no level fits: no pyramid";
        EXPECT_EQ(stats.boxes_read, 0u);
        continue;
      }
      const std::size_t first = bound == from2 ? 2 : 1;
      EXPECT_EQ(stats.first_kept, static_cast<int>(first));
      ASSERT_EQ(p.levels.size(), memory->levels.size());
      std::size_t kept = 0;
      for (std::size_t l = 1; l < p.levels.size(); ++l) {
        if (l < first) {
          EXPECT_EQ(p.levels[l], nullptr) << "level " << l << " does not fit the bound";
          continue;
        }
        ASSERT_NE(p.levels[l], nullptr);
        for (std::size_t c = 0; c < 2; ++c) expect_same_voxels(*p.levels[l]->channels[c], *memory->levels[l]->channels[c]);
        kept += level_bytes(l);
      }
      EXPECT_EQ(stats.kept_bytes, kept);
      EXPECT_LE(kept, bound);
      EXPECT_EQ(published, static_cast<int>(p.levels.size() - first) - 1);
      // Boxes start on blocks of the first kept level and each channel was read exactly once.
      const StreamedPyramidPlan plan = plan_streamed_pyramid(*a, 2, options);
      EXPECT_GT(sa->origins.size(), 4u);
      for (const glm::ivec3& o : sa->origins) EXPECT_EQ(o % plan.block, glm::ivec3(0));
      EXPECT_EQ(stats.bytes_read, a->byte_size() * 2);
      EXPECT_LE(sa->largest, std::max<std::size_t>(options.box_bytes, 8 * 8 * 4 * plan.block.x * plan.block.y * plan.block.z * bpv));
      EXPECT_LE(stats.peak_working_bytes, 2 * sa->largest);
    }
  }
}

// The open pass (io::survey_source) makes the same levels in the same read as the range grid:
// filed as Timepoint::levels they are the renderer's pyramid (pyramid_from_file), voxel for voxel
// the in-memory pyramid's, with the levels over the bound left out but still sized.
TEST(OpenPassLevels, TheSurveyMakesTheInMemoryPyramidsLevelsInItsOneRead) {
  const glm::ivec3 dims(67, 45, 21);
  const glm::dvec3 spacing(0.4, 0.4, 1.2);
  for (core::DataType type : {core::DataType::kU8, core::DataType::kU16, core::DataType::kF32}) {
    SCOPED_TRACE(core::data_type_name(type));
    auto a = random_volume(dims, type, spacing, 7), b = random_volume(dims, type, spacing, 8);
    auto memory = build_pyramid(timepoint_of({a, b}));
    ASSERT_EQ(memory->levels.size(), 3u);
    const std::size_t level2 = memory->levels[2]->channels[0]->byte_size() * 2;
    for (const std::size_t bound : {std::size_t{1} << 30, level2, std::size_t{16}}) {
      SCOPED_TRACE(bound);
      std::vector<io::SourceSurvey> surveys;
      auto streamed = std::make_shared<core::Timepoint>();
      std::vector<std::shared_ptr<DenseSource>> sources;
      for (const auto& dense : {a, b}) {
        sources.push_back(std::make_shared<DenseSource>(dense));
        io::SurveyLevels levels{spacing, 2, bound};
        auto survey = io::survey_source(sources.back(), dims, type, {8, 8, 3}, {8, 8, 3}, nullptr, levels);
        ASSERT_TRUE(survey.ok()) << survey.error().message;
        streamed->channels.push_back(io::surveyed_volume(survey.value(), dims, type, spacing));
        EXPECT_EQ(streamed->channels.back()->max_value(), dense->max_value());
        surveys.push_back(std::move(survey.value()));
      }
      io::attach_survey_levels(*streamed, surveys);
      const std::size_t first = bound == level2 ? 2 : 1;
      // Every box starts on a block of the first kept level (z steps of 3 rounded up to 4 there).
      const glm::ivec3 block = first == 2 ? glm::ivec3(4, 4, 2) : glm::ivec3(2, 2, 1);
      for (const glm::ivec3& o : sources[0]->origins) EXPECT_EQ(o % block, glm::ivec3(0));
      for (const auto& s : sources) EXPECT_EQ(s->origins.size(), sources[0]->origins.size());
      if (bound == 16) {
        EXPECT_TRUE(streamed->levels.empty()) << "no level fits: none is made";
        continue;
      }
      auto pyramid = pyramid_from_file(streamed);
      ASSERT_NE(pyramid, nullptr);
      ASSERT_EQ(pyramid->levels.size(), memory->levels.size());
      for (std::size_t l = 1; l < pyramid->levels.size(); ++l) {
        if (l < first) {
          EXPECT_EQ(pyramid->levels[l], nullptr) << "level " << l << " is over the bound";
          continue;
        }
        ASSERT_NE(pyramid->levels[l], nullptr);
        for (std::size_t c = 0; c < 2; ++c) {
          expect_same_voxels(*pyramid->levels[l]->channels[c], *memory->levels[l]->channels[c]);
          EXPECT_EQ(pyramid->levels[l]->channels[c]->significant_bits(), memory->levels[l]->channels[c]->significant_bits());
        }
      }
      if (first == 2) {
        ASSERT_EQ(pyramid->voxel_um.size(), 3u);
        EXPECT_EQ(pyramid->voxel_um[1], memory->levels[1]->channels[0]->spacing_um()) << "a level not kept is still sized";
        // A footprint that wants level 1 gets the next kept one.
        core::Camera camera = core::standard_camera(core::StandardView::kTop, glm::dvec3(dims) * spacing, 1.0,
                                                    core::Projection::kOrthographic);
        const double pixel = core::view_height_at_target(camera);
        const int height = static_cast<int>(pixel / (spacing.x * 2.0 * 1.1));  // a pixel a little over level 1's voxel
        EXPECT_EQ(level_for_footprint(*pyramid, camera, height), 2);
      }
    }
  }
}

TEST(StreamedPyramid, TiffPlanesAreReadWholeAndZarrChunksOnce) {
  const glm::ivec3 dims(64, 48, 40);
  auto a = random_volume(dims, core::DataType::kU16, {1.0, 1.0, 1.0});
  StreamedPyramidOptions options;
  options.box_bytes = 64 * 48 * 4 * 2;
  for (const glm::ivec3 granule : {glm::ivec3(64, 48, 1), glm::ivec3(32, 32, 16)}) {
    auto source = std::make_shared<DenseSource>(a);
    auto streamed = timepoint_of({streamed_copy(*a, source, granule)});
    auto built = build_streamed_pyramid(*streamed, options);
    ASSERT_TRUE(built.ok());
    for (const glm::ivec3& o : source->origins) {
      for (int axis = 0; axis < 3; ++axis) EXPECT_EQ(o[axis] % std::min(granule[axis], dims[axis]), 0) << axis;
    }
  }
}

TEST(StreamedPyramid, ADroppedTimepointStopsTheBuild) {
  auto a = random_volume({64, 64, 64}, core::DataType::kU16, {1.0, 1.0, 1.0});
  auto source = std::make_shared<DenseSource>(a, std::chrono::microseconds(2000));
  std::shared_ptr<core::Timepoint> tp = timepoint_of({streamed_copy(*a, source, {16, 16, 16})});
  StreamedPyramidOptions bounds;
  bounds.kept_bytes = std::size_t{1} << 20;
  bounds.box_bytes = 16 << 10;  // 32 boxes of 32x16x16
  PyramidBuilder builder(8, bounds);
  EXPECT_EQ(builder.find_or_request(tp), nullptr);
  while (true) {  // the build has started reading
    std::lock_guard lock(source->mutex_);
    if (!source->origins.empty()) break;
  }
  std::weak_ptr<const core::Timepoint> weak = tp;
  tp.reset();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (builder.cancelled() == 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(builder.cancelled(), 1u);
  EXPECT_EQ(builder.built(), 0u);
  std::lock_guard lock(source->mutex_);
  EXPECT_LT(source->origins.size(), 16u) << "it stopped well before reading every box";
}

std::shared_ptr<const LevelPyramid> wait_for_pyramid(PyramidBuilder& builder, const std::shared_ptr<const core::Timepoint>& tp) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    auto p = builder.find_or_request(tp);
    if (p && p->complete) return p;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return nullptr;
}

TEST(StreamedPyramid, TheBuilderKeepsStreamedLevelsWithinItsBound) {
  const glm::ivec3 dims(128, 128, 32);
  const glm::dvec3 spacing(1.0, 1.0, 4.0);  // levels 128x128x32, 64x64x32, 32x32x32 (4 µm voxels)
  auto a = random_volume(dims, core::DataType::kU16, spacing, 3);
  auto b = random_volume(dims, core::DataType::kU16, spacing, 4);
  auto memory = build_pyramid(timepoint_of({a}));
  ASSERT_EQ(memory->levels.size(), 3u);
  // Level 1 (256 KiB) does not fit a 100 KiB bound; level 2 (64 KiB) does, but not two of them.
  StreamedPyramidOptions bounds;
  bounds.kept_bytes = 100 << 10;
  PyramidBuilder builder(8, bounds);
  std::shared_ptr<const core::Timepoint> ta = timepoint_of({streamed_copy(*a, std::make_shared<DenseSource>(a), {32, 32, 32})});
  std::shared_ptr<const core::Timepoint> tb = timepoint_of({streamed_copy(*b, std::make_shared<DenseSource>(b), {32, 32, 32})});
  auto pa = wait_for_pyramid(builder, ta);
  ASSERT_NE(pa, nullptr);
  ASSERT_EQ(pa->levels.size(), 3u);
  EXPECT_EQ(pa->levels[1], nullptr);
  ASSERT_NE(pa->levels[2], nullptr);
  expect_same_voxels(*pa->levels[2]->channels[0], *memory->levels[2]->channels[0]);
  // The footprint never draws a level that is not kept: a pixel of 3 base voxels wants level 1
  // (2-voxel voxels) and gets the next kept one, level 2; one of 5 gets level 2 (4-voxel voxels);
  // one of a voxel gets the base.
  core::Camera camera;
  const double view_um = core::view_height_at_target(camera);
  EXPECT_EQ(level_for_footprint(*pa, camera, static_cast<int>(view_um / 3.0)), 2);
  EXPECT_EQ(level_for_footprint(*pa, camera, static_cast<int>(view_um / 5.0)), 2);
  EXPECT_EQ(level_for_footprint(*pa, camera, static_cast<int>(view_um)), 0);
  LevelPyramid coarsest_missing = *pa;
  coarsest_missing.levels[2].reset();
  EXPECT_EQ(level_for_footprint(coarsest_missing, camera, static_cast<int>(view_um / 5.0)), 0);
  // Two streamed pyramids do not fit one bound together: the second evicts the first.
  auto pb = wait_for_pyramid(builder, tb);
  ASSERT_NE(pb, nullptr);
  EXPECT_EQ(builder.streamed_bytes(), pb->levels[2]->channels[0]->byte_size());
  EXPECT_LE(builder.streamed_bytes(), bounds.kept_bytes);
  EXPECT_EQ(builder.built(), 2u);
}

TEST(StreamedPyramid, AFailedReadLeavesTheBaseAloneAndIsNotRetriedForever) {
  auto a = random_volume({64, 64, 64}, core::DataType::kU16, {1.0, 1.0, 1.0});
  auto source = std::make_shared<DenseSource>(a);
  source->fail = true;
  std::shared_ptr<const core::Timepoint> tp = timepoint_of({streamed_copy(*a, source, {32, 32, 32})});
  PyramidBuilder builder;
  auto p = wait_for_pyramid(builder, tp);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->levels.size(), 1u) << "no coarser level: interactive frames draw the base";
  std::size_t reads = 0;
  {
    std::lock_guard lock(source->mutex_);
    reads = source->origins.size();
  }
  for (int i = 0; i < 20; ++i) EXPECT_NE(builder.find_or_request(tp), nullptr);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::lock_guard lock(source->mutex_);
  EXPECT_EQ(source->origins.size(), reads) << "not rebuilt";
}

TEST(StreamedBrickRanges, TheGridCoversEveryBrickAndLeavesEmptyOnesEmpty) {
  const glm::ivec3 dims(70, 50, 40);
  for (core::DataType type : {core::DataType::kU16, core::DataType::kF32}) {
    SCOPED_TRACE(core::data_type_name(type));
    auto dense = std::make_shared<core::Volume>(dims, type, glm::dvec3(1.0));
    const auto set = [&](int x, int y, int z, float v) {
      if (type == core::DataType::kU16) dense->as<std::uint16_t>()[dense->index(x, y, z)] = static_cast<std::uint16_t>(v);
      else dense->as<float>()[dense->index(x, y, z)] = v;
    };
    for (int z = 5; z < 9; ++z)
      for (int y = 4; y < 10; ++y)
        for (int x = 3; x < 12; ++x) set(x, y, z, 1000.0f + static_cast<float>(x + y + z));
    set(60, 40, 30, 300.0f);
    if (type == core::DataType::kF32) {
      set(40, 10, 20, std::numeric_limits<float>::infinity());
      set(20, 40, 35, std::numeric_limits<float>::quiet_NaN());
    }
    dense->compute_range();
    // The grid as a reader's pass makes it: boxes that do not align with its cells.
    auto grid = std::make_shared<core::ValueRangeGrid>(dims, type);
    EXPECT_EQ(grid->cell_edge(), core::ValueRangeGrid::kMinCellEdge);
    const glm::ivec3 step(13, 7, 5);
    for (int z = 0; z < dims.z; z += step.z)
      for (int y = 0; y < dims.y; y += step.y)
        for (int x = 0; x < dims.x; x += step.x) {
          const glm::ivec3 size = glm::min(step, dims - glm::ivec3(x, y, z));
          std::vector<std::byte> box(static_cast<std::size_t>(size.x * size.y * size.z) * core::bytes_per_voxel(type));
          ASSERT_TRUE(dense->read_box({x, y, z}, size, box).ok());
          grid->merge_box({x, y, z}, size, box);
        }
    double lo = -1, hi = -1;
    ASSERT_TRUE(grid->range(lo, hi));
    EXPECT_EQ(lo, dense->min_value());
    EXPECT_EQ(hi, dense->max_value());
    auto streamed = streamed_copy(*dense, std::make_shared<DenseSource>(dense), {16, 16, 16}, grid);
    for (int core : {16, 32}) {
      const BrickLayout layout = make_brick_layout(dims, core);
      const auto exact = brick_value_ranges(*dense, layout);
      const auto coarse = brick_value_ranges(*streamed, layout);
      ASSERT_EQ(coarse.size(), exact.size());
      int empty = 0;
      for (std::size_t i = 0; i < layout.bricks.size(); ++i) {
        EXPECT_LE(coarse[i * 2], exact[i * 2]) << "brick " << i;
        EXPECT_GE(coarse[i * 2 + 1], exact[i * 2 + 1]) << "brick " << i;
        if (coarse[i * 2 + 1] <= 0.0f) ++empty;
        // A brick whose box, widened to whole cells, holds only zeros is empty in the grid too.
        const Brick& b = layout.bricks[i];
        const int e = grid->cell_edge();
        const glm::ivec3 lo_cell = b.tex_lo / e * e, hi_cell = glm::min((b.tex_hi + e - 1) / e * e, dims);
        float widened = 0.0f;
        for (int z = lo_cell.z; z < hi_cell.z; ++z)
          for (int y = lo_cell.y; y < hi_cell.y; ++y)
            for (int x = lo_cell.x; x < hi_cell.x; ++x) {
              float v = static_cast<float>(dense->raw(x, y, z));
              if (std::isnan(v)) v = 0.0f;
              if (std::isinf(v)) v = static_cast<float>(dense->max_value());
              widened = std::max(widened, v);
            }
        if (widened == 0.0f) {
          EXPECT_EQ(coarse[i * 2 + 1], 0.0f) << "brick " << i;
        }
      }
      EXPECT_GT(empty, static_cast<int>(layout.bricks.size()) / 3) << "most bricks are empty before any read";
    }
  }
  // Without a grid every brick is unknown (never culled).
  auto plain = std::make_shared<core::Volume>(core::Volume::streamed(
      dims, core::DataType::kU8, glm::dvec3(1.0), std::make_shared<DenseSource>(std::make_shared<core::Volume>(dims, core::DataType::kU8))));
  const auto unknown = brick_value_ranges(*plain, make_brick_layout(dims, 32));
  for (std::size_t i = 0; i < unknown.size(); i += 2) EXPECT_EQ(unknown[i + 1], kUnknownBrickRange[1]);
}

TEST(StreamedBrickRanges, TheGridStaysSmallForLargeChannels) {
  const core::ValueRangeGrid grid({2048, 2048, 256}, core::DataType::kU16);
  EXPECT_EQ(grid.cell_edge(), 16);
  EXPECT_LE(grid.bytes(), std::size_t{2} << 20);
}

}  // namespace
}  // namespace fluocast::render
