// Multiresolution (issue #9): pyramid levels equal the CPU twin's downsample voxel for voxel,
// halving is anisotropy-aware, the footprint picks the right level, the background builder
// delivers, and level frame set-ups keep the base's box, scales and opacity per µm.
#include <gtest/gtest.h>

#include <chrono>
#include <algorithm>
#include <random>
#include <thread>

#include "core/demo_dataset.hpp"
#include "reference/render/reference_downsample.hpp"
#include "render/default_scene.hpp"
#include "render/level_pyramid.hpp"

namespace fluocast::render {
namespace {

std::shared_ptr<core::Volume> random_volume(glm::ivec3 dims, core::DataType type, glm::dvec3 spacing) {
  auto v = std::make_shared<core::Volume>(dims, type, spacing);
  std::mt19937 rng(7);
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        const std::size_t i = v->index(x, y, z);
        switch (type) {
          case core::DataType::kU8: v->as<std::uint8_t>()[i] = static_cast<std::uint8_t>(rng() % 256); break;
          case core::DataType::kU16: v->as<std::uint16_t>()[i] = static_cast<std::uint16_t>(rng() % 4096); break;
          case core::DataType::kF32: v->as<float>()[i] = static_cast<float>(rng() % 1000) / 7.0f; break;
        }
      }
  v->compute_range();
  return v;
}

TEST(LevelPyramid, FactorsAreAnisotropyAware) {
  EXPECT_EQ(pyramid_factors({0.4, 0.4, 1.2}, {256, 256, 64}), glm::ivec3(2, 2, 1));  // z already 3x coarser
  EXPECT_EQ(pyramid_factors({0.8, 0.8, 1.2}, {128, 128, 64}), glm::ivec3(2, 2, 2));  // 1.2 < 2 * 0.8
  EXPECT_EQ(pyramid_factors({1.0, 1.0, 1.0}, {64, 64, 1}), glm::ivec3(2, 2, 1));     // one slice stays
  EXPECT_EQ(pyramid_factors({0.5, 0.5, 0.5}, {64, 64, 64}), glm::ivec3(2, 2, 2));
}

TEST(LevelPyramid, LevelsMatchTheCpuTwin) {
  for (core::DataType type : {core::DataType::kU8, core::DataType::kU16, core::DataType::kF32}) {
    SCOPED_TRACE(core::data_type_name(type));
    auto tp = std::make_shared<core::Timepoint>();
    tp->channels.push_back(random_volume({67, 45, 21}, type, {0.4, 0.4, 1.2}));  // odd sizes: clipped blocks
    tp->channels.push_back(random_volume({67, 45, 21}, type, {0.4, 0.4, 1.2}));
    auto pyramid = build_pyramid(tp, 8);
    ASSERT_GE(pyramid->levels.size(), 3u);
    const glm::dvec3 extent = glm::dvec3(67, 45, 21) * glm::dvec3(0.4, 0.4, 1.2);
    for (std::size_t l = 1; l < pyramid->levels.size(); ++l) {
      for (std::size_t c = 0; c < 2; ++c) {
        const core::Volume& above = *pyramid->levels[l - 1]->channels[c];
        const core::Volume& level = *pyramid->levels[l]->channels[c];
        const auto expected = reference::reference_downsample(above, pyramid_factors(above.spacing_um(), above.dims()));
        ASSERT_EQ(level.dims(), expected.dims) << "level " << l;
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(level.dims()[a] * level.spacing_um()[a], extent[a], 1e-9);
        for (int z = 0; z < level.dims().z; ++z)
          for (int y = 0; y < level.dims().y; ++y)
            for (int x = 0; x < level.dims().x; ++x) {
              ASSERT_EQ(level.raw(x, y, z), expected.values[level.index(x, y, z)]) << "level " << l << " at " << x << "," << y << "," << z;
            }
      }
    }
    // The first level keeps z (0.4 x 0.4 x 1.2 µm voxels), the second halves it too.
    EXPECT_EQ(pyramid->levels[1]->channels[0]->dims(), glm::ivec3(34, 23, 21));
    EXPECT_EQ(pyramid->levels[2]->channels[0]->dims(), glm::ivec3(17, 12, 11));
  }
}

TEST(LevelPyramid, FootprintPicksTheLevel) {
  core::DemoOptions options;
  options.dims = {128, 128, 32};
  options.voxel_size_um = {0.5, 0.5, 0.5};
  auto dataset = core::make_demo_dataset(options);
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  auto pyramid = build_pyramid(tp.value(), 16);
  ASSERT_GE(pyramid->levels.size(), 3u);
  core::Scene scene = make_default_scene(dataset->info(), 1.0);
  const double height_um = core::view_height_at_target(scene.view.camera);
  // One pixel per base voxel -> level 0; a view 4x smaller -> 4x coarser voxels (level 2).
  const int full = static_cast<int>(height_um / 0.5);
  EXPECT_EQ(level_for_footprint(*pyramid, scene.view.camera, full), 0);
  EXPECT_EQ(level_for_footprint(*pyramid, scene.view.camera, full / 2), 1);
  EXPECT_EQ(level_for_footprint(*pyramid, scene.view.camera, full / 4), 2);
}

TEST(LevelPyramid, LevelFrameSetupKeepsBoxScaleAndOpacity) {
  core::DemoOptions options;
  options.dims = {64, 64, 16};
  auto dataset = core::make_demo_dataset(options);
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  auto pyramid = build_pyramid(tp.value(), 16);
  core::Scene scene = make_default_scene(dataset->info(), 1.0);
  auto base = make_frame_setup(tp.value().get(), scene, 64, 64);
  ASSERT_TRUE(base.ok());
  auto level = make_level_frame_setup(base.value(), *pyramid->levels[1], scene, 64, 64);
  ASSERT_TRUE(level.ok()) << level.error().message;
  EXPECT_EQ(level->extent, base->extent);
  EXPECT_EQ(level->dims, pyramid->levels[1]->channels[0]->dims());
  EXPECT_GT(level->step_um, base->step_um);
  EXPECT_FLOAT_EQ(level->step_ratio / level->step_um, base->step_ratio / base->step_um);
  for (std::size_t i = 0; i < base->channel_block.size(); ++i) {
    EXPECT_EQ(level->channel_block[i].color_scale[3], base->channel_block[i].color_scale[3]);
  }
}

// Levels are handed out as they are made, finest first: every view but the last is incomplete and
// one level longer than the one before, and the final pyramid is the same as without a callback.
TEST(LevelPyramid, PublishesEachLevelAsItIsBuilt) {
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(random_volume({128, 64, 16}, core::DataType::kU8, {1.0, 1.0, 1.0}));
  std::vector<std::size_t> sizes;
  auto pyramid = build_pyramid(tp, 8, 8, [&](const LevelPyramid& so_far) {
    EXPECT_FALSE(so_far.complete);
    EXPECT_EQ(so_far.levels.front(), tp);
    sizes.push_back(so_far.levels.size());
  });
  EXPECT_TRUE(pyramid->complete);
  ASSERT_EQ(pyramid->levels.size(), 5u);  // 128, 64, 32, 16, 8 voxels along x
  EXPECT_EQ(sizes, (std::vector<std::size_t>{2, 3, 4}));
  auto plain = build_pyramid(tp, 8);
  ASSERT_EQ(plain->levels.size(), pyramid->levels.size());
  for (std::size_t l = 1; l < plain->levels.size(); ++l) {
    const core::Volume& a = *plain->levels[l]->channels.front();
    const core::Volume& b = *pyramid->levels[l]->channels.front();
    ASSERT_EQ(a.dims(), b.dims());
    EXPECT_TRUE(std::ranges::equal(a.bytes(), b.bytes())) << "level " << l;
  }
}

TEST(PyramidBuilder, BuildsInTheBackgroundAndPrefersFileLevels) {
  PyramidBuilder builder;
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(random_volume({64, 64, 16}, core::DataType::kU16, {1.0, 1.0, 1.0}));
  std::shared_ptr<const core::Timepoint> base = tp;
  EXPECT_EQ(builder.find_or_request(base), nullptr);
  std::shared_ptr<const LevelPyramid> pyramid;
  for (int i = 0; i < 500 && !(pyramid && pyramid->complete); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    pyramid = builder.find_or_request(base);
    if (pyramid) {
      EXPECT_GE(pyramid->levels.size(), 2u) << "a published pyramid has at least one coarser level";
    }
  }
  ASSERT_NE(pyramid, nullptr);
  EXPECT_TRUE(pyramid->complete);
  EXPECT_EQ(pyramid->levels.front(), nullptr) << "the builder never keeps the base alive";
  EXPECT_FALSE(pyramid->from_file);
  EXPECT_GE(pyramid->levels.size(), 2u);
  EXPECT_EQ(builder.built(), 1u);

  // A timepoint carrying the file's levels is ready at once and never built.
  auto with_levels = std::make_shared<core::Timepoint>();
  with_levels->channels.push_back(random_volume({64, 64, 16}, core::DataType::kU16, {1.0, 1.0, 1.0}));
  with_levels->levels.push_back({random_volume({32, 32, 8}, core::DataType::kU16, {2.0, 2.0, 2.0})});
  std::shared_ptr<const core::Timepoint> file_base = with_levels;
  auto file = builder.find_or_request(file_base);
  ASSERT_NE(file, nullptr);
  EXPECT_TRUE(file->from_file);
  EXPECT_EQ(file->levels.size(), 2u);
  EXPECT_EQ(builder.built(), 1u);

  // Once its base is gone, a pyramid's levels are freed by the next request (for any timepoint).
  std::weak_ptr<const core::Timepoint> level1 = file->levels[1];
  file.reset();
  file_base.reset();
  with_levels.reset();
  EXPECT_FALSE(level1.expired()) << "kept until the builder next looks";
  auto other = std::make_shared<core::Timepoint>();
  other->channels.push_back(random_volume({8, 8, 8}, core::DataType::kU8, {1.0, 1.0, 1.0}));
  std::shared_ptr<const core::Timepoint> other_base = other;
  (void)builder.find_or_request(other_base);
  EXPECT_TRUE(level1.expired()) << "the coarse levels of a dropped timepoint outlived it";
}

}  // namespace
}  // namespace fluocast::render
