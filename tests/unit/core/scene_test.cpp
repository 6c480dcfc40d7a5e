#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/scene.hpp"

namespace fluocast::core {
namespace {

TEST(SceneValidation, DefaultsAreValid) {
  EXPECT_TRUE(validate(ChannelParams{}));
  EXPECT_TRUE(validate(ViewParams{}));
}

TEST(SceneValidation, NaNAndOutOfRangeAreRejectedWithFieldName) {
  ChannelParams p;
  p.gamma = std::numeric_limits<float>::quiet_NaN();
  auto s = validate(p);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(s.error().message.find("gamma"), std::string::npos);

  p = ChannelParams{};
  p.alpha = 1.5f;
  EXPECT_FALSE(validate(p));

  p = ChannelParams{};
  p.low_threshold = 0.8f;
  p.high_threshold = 0.2f;
  EXPECT_FALSE(validate(p));

  p = ChannelParams{};
  p.low_threshold = p.high_threshold = 0.4f;  // equal thresholds are a legal (thin) window
  EXPECT_TRUE(validate(p));
}

TEST(SceneValidation, CameraMustBeFiniteWithUnitQuaternion) {
  ViewParams v;
  v.camera.orientation = glm::dquat(2, 0, 0, 0);
  EXPECT_FALSE(validate(v));
  v = ViewParams{};
  v.camera.target.x = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(validate(v));
  v = ViewParams{};
  v.sample_distance_voxels = 0.0f;
  EXPECT_FALSE(validate(v));
  v = ViewParams{};
  v.camera.distance = -1.0;
  EXPECT_FALSE(validate(v));
}

}  // namespace
}  // namespace fluocast::core
