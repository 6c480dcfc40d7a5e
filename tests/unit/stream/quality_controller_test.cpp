#include "stream/quality_controller.hpp"

#include <limits>

#include <gtest/gtest.h>

namespace fluocast::stream {
namespace {

TEST(ResolutionController, ShrinksToMeetTheBudgetAndGrowsBackWhenThereIsRoom) {
  ResolutionController controller(0.25);
  EXPECT_EQ(controller.scale(), 1.0);
  // Frames take 4x the budget at full size: the pixel count must drop ~4x, i.e. scale -> ~0.5.
  for (int i = 0; i < 20; ++i) {
    const double scale = controller.scale();
    const double frame_ms = 132.0 * scale * scale;  // time proportional to pixels
    controller.record(frame_ms, scale, 33.0);
  }
  EXPECT_NEAR(controller.scale(), 0.5, 0.06);
  // A much faster renderer lets the scale climb back to full size.
  for (int i = 0; i < 20; ++i) {
    const double scale = controller.scale();
    controller.record(5.0 * scale * scale, scale, 33.0);
  }
  EXPECT_EQ(controller.scale(), 1.0);
}

TEST(ResolutionController, StaysWithinBoundsAndIgnoresNonsense) {
  ResolutionController controller(0.25);
  for (int i = 0; i < 50; ++i) controller.record(100000.0, controller.scale(), 33.0);
  EXPECT_EQ(controller.scale(), 0.25);
  controller.record(-1.0, 0.5, 33.0);
  controller.record(std::numeric_limits<double>::quiet_NaN(), 0.5, 33.0);
  controller.record(10.0, 0.0, 33.0);
  EXPECT_EQ(controller.scale(), 0.25);
  controller.reset();
  EXPECT_EQ(controller.scale(), 1.0);
}

TEST(ResolutionController, SmallFluctuationsDoNotMoveTheScale) {
  ResolutionController controller(0.25);
  for (int i = 0; i < 10; ++i) controller.record(132.0 * controller.scale() * controller.scale(), controller.scale(), 33.0);
  const double settled = controller.scale();
  // +-5% jitter in frame time must not change the image size (hysteresis).
  for (int i = 0; i < 10; ++i) {
    const double jitter = (i % 2 == 0) ? 1.05 : 0.95;
    controller.record(132.0 * settled * settled * jitter, controller.scale(), 33.0);
  }
  EXPECT_EQ(controller.scale(), settled);
}

TEST(QualitySettings, ValidationRejectsOutOfRangeValues) {
  EXPECT_TRUE(validate(QualitySettings{}).ok());
  QualitySettings s;
  s.frame_budget_ms = 0.0;
  EXPECT_FALSE(validate(s).ok());
  s = {};
  s.still.quality = 101;
  EXPECT_FALSE(validate(s).ok());
  s = {};
  s.min_scale = 0.0;
  EXPECT_FALSE(validate(s).ok());
  s = {};
  s.still_delay = std::chrono::milliseconds(-1);
  EXPECT_FALSE(validate(s).ok());
  s = {};
  s.interactive_step_factor = 0.5;
  EXPECT_FALSE(validate(s).ok());
}

}  // namespace
}  // namespace fluocast::stream
