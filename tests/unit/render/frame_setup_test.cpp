#include "render/frame_setup.hpp"

#include <gtest/gtest.h>

#include <cmath>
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
  const auto mm = brick_min_max(v, bricks);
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

}  // namespace
}  // namespace fluocast::render
