#include "render/frame_setup.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <functional>
#include <limits>

#include "core/demo_dataset.hpp"
#include "render/default_scene.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {
namespace {

class FrameSetupTest : public ::testing::Test {
 protected:
  void SetUp() override {
    core::DemoOptions options;
    options.dims = {16, 16, 4};
    options.voxel_size_um = {0.5, 0.5, 2.0};
    dataset_ = core::make_demo_dataset(options);
    timepoint_ = dataset_->timepoint(0).value();
    scene_ = make_default_scene(dataset_->info(), 2.0);
  }
  std::shared_ptr<core::Dataset> dataset_;
  std::shared_ptr<const core::Timepoint> timepoint_;
  core::Scene scene_;
};

TEST_F(FrameSetupTest, BoxAndStepFollowTheVoxelSpacing) {
  auto f = make_frame_setup(timepoint_.get(), scene_, 200, 100);
  ASSERT_TRUE(f.ok()) << f.error().message;
  EXPECT_FLOAT_EQ(f->extent.x, 8.0f);
  EXPECT_FLOAT_EQ(f->extent.z, 8.0f);
  EXPECT_FLOAT_EQ(f->box_lo.x, -4.0f);
  EXPECT_FLOAT_EQ(f->box_hi.z, 4.0f);
  // Step = sample distance (0.5 voxel) of the finest axis (0.5 µm).
  EXPECT_FLOAT_EQ(f->step_um, 0.25f);
  EXPECT_FLOAT_EQ(f->step_ratio, 0.5f);
  EXPECT_GE(f->max_steps * f->step_um, std::sqrt(3.0f) * 8.0f);
  // Orthographic half extents keep the aspect ratio.
  EXPECT_FLOAT_EQ(f->half_view.x, 2.0f * f->half_view.y);
  EXPECT_EQ(f->cast_channels.size(), 3u);
  EXPECT_FALSE(f->gradients);
}

TEST_F(FrameSetupTest, PacksTheTransferFunctionWithTheIntensityScale) {
  scene_.channels[1].invert = true;
  scene_.channels[1].gamma = 2.0f;
  scene_.channels[1].shading = true;
  auto f = make_frame_setup(timepoint_.get(), scene_, 10, 10);
  ASSERT_TRUE(f.ok());
  const GpuChannelTf& tf = f->channel_block[1];
  EXPECT_FLOAT_EQ(tf.color_scale[3], static_cast<float>(timepoint_->channels[1]->intensity_scale()));
  EXPECT_GT(tf.color_scale[3], 10.0f) << "12-bit data is scaled up (SPEC §1)";
  EXPECT_EQ(tf.window[3], 1.0f);
  EXPECT_EQ(tf.tone[2], 2.0f);
  EXPECT_EQ(tf.emission[2], scene_.channels[1].shading_strength);
  EXPECT_TRUE(f->gradients) << "shading needs gradients";
}

TEST_F(FrameSetupTest, BoundaryTermIsIdentityAtDefaults) {
  core::ChannelParams p;
  EXPECT_FALSE(boundary_active(p));
  p.boundary_low = 0.1f;
  EXPECT_TRUE(boundary_active(p));
}

TEST_F(FrameSetupTest, SkipsHiddenAndTransparentChannels) {
  scene_.channels[0].visible = false;
  scene_.channels[2].alpha = 0.0f;
  auto f = make_frame_setup(timepoint_.get(), scene_, 10, 10);
  ASSERT_TRUE(f.ok());
  ASSERT_EQ(f->cast_channels.size(), 1u);
  EXPECT_EQ(f->cast_channels[0], 1);
  EXPECT_EQ(f->skipped_channels, 2);
}

TEST_F(FrameSetupTest, RejectsBadJobsWithClearErrors) {
  EXPECT_EQ(make_frame_setup(timepoint_.get(), scene_, 0, 10).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(make_frame_setup(timepoint_.get(), scene_, 10, kMaxImageSize + 1).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(make_frame_setup(nullptr, scene_, 10, 10).error().code, core::ErrorCode::kInvalidArgument);
  core::Timepoint empty;
  EXPECT_EQ(make_frame_setup(&empty, scene_, 10, 10).error().code, core::ErrorCode::kInvalidArgument);
  core::Scene inf = scene_;
  inf.view.camera.distance = std::numeric_limits<double>::infinity();
  inf.view.camera.target.x = std::numeric_limits<double>::quiet_NaN();
  auto bad_camera = make_frame_setup(timepoint_.get(), inf, 10, 10);
  ASSERT_FALSE(bad_camera.ok());
  EXPECT_NE(bad_camera.error().message.find("target"), std::string::npos) << bad_camera.error().message;
  core::Timepoint many;
  core::Scene many_scene;
  for (int c = 0; c < kMaxChannels + 1; ++c) {
    many.channels.push_back(timepoint_->channels[0]);
    many_scene.channels.emplace_back();
  }
  many_scene.view = scene_.view;
  EXPECT_EQ(make_frame_setup(&many, many_scene, 10, 10).error().code, core::ErrorCode::kUnsupported);
}

TEST(TransparentRange, FollowsTheWindowInversionAndOffsets) {
  core::ChannelParams p;
  p.low_threshold = 0.3f;
  p.soft_threshold = 0.1f;
  const GpuChannelTf tf = pack_channel(p, 2.0);  // x = 2 * stored
  EXPECT_TRUE(transparent_range(tf, 0.0f, 0.09f));   // x <= 0.18 < 0.3 - 0.1
  EXPECT_FALSE(transparent_range(tf, 0.0f, 0.11f));  // reaches the soft band
  p.invert = true;
  const GpuChannelTf inverted = pack_channel(p, 2.0);
  EXPECT_FALSE(transparent_range(inverted, 0.0f, 0.09f)) << "inverted: dark voxels are bright";
  EXPECT_TRUE(transparent_range(inverted, 0.45f, 0.5f));  // 1 - x in [0, 0.1]
  core::ChannelParams offsets;
  offsets.offset_low = 0.5f;
  EXPECT_TRUE(transparent_range(pack_channel(offsets, 1.0), 0.0f, 0.45f));
  offsets.boundary_low = 0.2f;  // boundary extraction may raise x above o_low
  EXPECT_FALSE(transparent_range(pack_channel(offsets, 1.0), 0.0f, 0.45f));
}

TEST(BrickMinMax, CoversEveryVoxelFilteringReadsFromInsideABrick) {
  core::Volume v({17, 9, 1}, core::DataType::kU8);
  auto data = v.as<std::uint8_t>();
  data[v.index(8, 0, 0)] = 255;  // first voxel of brick 1: also read by samples in brick 0
  data[v.index(16, 8, 0)] = 51;  // the last voxel: brick (2, 1, 0) only
  v.compute_range();
  glm::ivec3 bricks{0};
  const auto mm = brick_min_max(v, 8, bricks);
  EXPECT_EQ(bricks, glm::ivec3(3, 2, 1));
  auto max_at = [&](int x, int y) { return mm[(static_cast<std::size_t>(y) * bricks.x + x) * 2 + 1]; };
  EXPECT_FLOAT_EQ(max_at(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(max_at(1, 0), 1.0f);
  EXPECT_FLOAT_EQ(max_at(2, 0), 0.2f) << "voxel (16, 8) is the upper filter neighbour of samples in brick (2, 0)";
  EXPECT_FLOAT_EQ(max_at(2, 1), 0.2f);
  EXPECT_FLOAT_EQ(max_at(1, 1), 0.2f);
  EXPECT_FLOAT_EQ(max_at(0, 1), 0.0f) << "neither voxel is read from brick (0, 1)";
  EXPECT_FLOAT_EQ(mm[0], 0.0f);
}

TEST(BrickMinMax, FinerBricksCoverTheirFilterSupportToo) {
  core::Volume v({9, 1, 1}, core::DataType::kU8);
  auto data = v.as<std::uint8_t>();
  data[v.index(4, 0, 0)] = 255;  // first voxel of 4-brick 2: the upper neighbour of samples in brick 1
  v.compute_range();
  glm::ivec3 bricks{0};
  const auto mm = brick_min_max(v, 2, bricks);
  EXPECT_EQ(bricks, glm::ivec3(5, 1, 1));
  auto max_at = [&](int x) { return mm[static_cast<std::size_t>(x) * 2 + 1]; };
  EXPECT_FLOAT_EQ(max_at(0), 0.0f);
  EXPECT_FLOAT_EQ(max_at(1), 1.0f) << "samples in [2, 4) read voxel 4";
  EXPECT_FLOAT_EQ(max_at(2), 1.0f);
  EXPECT_FLOAT_EQ(max_at(3), 0.0f);
}

TEST(BrickMinMax, TheFinestGridWithinTheBrickBudget) {
  EXPECT_EQ(occupancy_brick_size({128, 128, 32}), 2);  // 65536 bricks of 2³
  EXPECT_EQ(occupancy_brick_size({256, 256, 256}), 4);  // 2³: 2M bricks, over the budget
  EXPECT_EQ(occupancy_brick_size({512, 512, 512}), 8);
  EXPECT_EQ(occupancy_brick_size({4096, 4096, 512}), 8) << "the coarsest grid when none fits";
}

TEST(TfSpecializations, ABitStaysOnlyWhenNoChannelUsesTheFeature) {
  const unsigned all = kTfPlainWindow | kTfNoBoundary | kTfGammaOne | kTfAlphaPowerOne | kTfNoShading;
  core::ChannelParams defaults;
  std::array<GpuChannelTf, 2> block = {pack_channel(defaults, 1.0), pack_channel(defaults, 1.0)};
  EXPECT_EQ(tf_specializations(block.data(), 2), all) << "SPEC defaults use none of the features";
  EXPECT_EQ(tf_specializations(block.data(), 0), all);
  core::ChannelParams soft = defaults;
  soft.soft_threshold = 0.1f;  // a soft edge at thresholds 0 and 1 never applies to x in [0, 1]
  block[1] = pack_channel(soft, 1.0);
  EXPECT_EQ(tf_specializations(block.data(), 2), all);
  auto without = [&](const std::function<void(core::ChannelParams&)>& change) {
    core::ChannelParams p = defaults;
    change(p);
    block[1] = pack_channel(p, 1.0);
    return all & ~tf_specializations(block.data(), 2);
  };
  EXPECT_EQ(without([](core::ChannelParams& p) { p.low_threshold = 0.01f; }), kTfPlainWindow);
  EXPECT_EQ(without([](core::ChannelParams& p) { p.high_threshold = 0.99f; }), kTfPlainWindow);
  EXPECT_EQ(without([](core::ChannelParams& p) { p.invert = true; }), kTfPlainWindow);
  EXPECT_EQ(without([](core::ChannelParams& p) { p.boundary_low = 0.1f; }), kTfNoBoundary);
  EXPECT_EQ(without([](core::ChannelParams& p) { p.gamma = 0.5f; }), kTfGammaOne);
  EXPECT_EQ(without([](core::ChannelParams& p) { p.alpha_power = 2.0f; }), kTfAlphaPowerOne);
  EXPECT_EQ(without([](core::ChannelParams& p) { p.shading = true; }), kTfNoShading);
  EXPECT_EQ(tf_specializations(block.data(), 1), all) << "only the first channel is in the pass";
}

}  // namespace
}  // namespace fluocast::render
