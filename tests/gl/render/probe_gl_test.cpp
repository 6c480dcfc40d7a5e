// The CPU value probe against the GPU image (issue #7): in MIP its per-channel maximum equals the
// GPU's raw maximum projection pixel by pixel; in DVR it finds a visible sample exactly where the
// GPU image is lit. Small sizes: llvmpipe.
#include <cmath>
#include <future>

#include <gtest/gtest.h>

#include "core/camera.hpp"
#include "gl_test_support.hpp"
#include "render/frame_setup.hpp"
#include "render/probe.hpp"

namespace fluocast::render {
namespace {

using testing::ImageResult;

ImageResult render_raw(RenderThread& thread, std::shared_ptr<const core::Timepoint> tp, const core::Scene& scene, int w,
                       int h, int raw_channel) {
  auto promise = std::make_shared<std::promise<ImageResult>>();
  auto future = promise->get_future();
  RenderJob job;
  job.timepoint = std::move(tp);
  job.scene = scene;
  job.width = w;
  job.height = h;
  job.raw_max_channel = raw_channel;
  job.on_done = [promise](ImageResult r) { promise->set_value(std::move(r)); };
  thread.submit(7, std::move(job));
  if (future.wait_for(std::chrono::seconds(120)) != std::future_status::ready) {
    return core::make_error(core::ErrorCode::kInternal, "render timed out");
  }
  return future.get();
}

struct Fixture {
  std::shared_ptr<testing::CapturedLog> log = std::make_shared<testing::CapturedLog>();
  std::unique_ptr<RenderThread> thread = testing::start_thread(log);
  std::shared_ptr<core::Dataset> dataset = testing::small_demo();
  std::shared_ptr<const core::Timepoint> tp = *dataset->timepoint(0);
  core::Scene scene = make_default_scene(dataset->info(), 1.0);
};

TEST(ProbeGl, MipMaximumMatchesTheGpuRawProjection) {
  Fixture f;
  ASSERT_NE(f.thread, nullptr);
  f.scene.view.mode = core::RenderMode::kMip;
  core::orbit(f.scene.view.camera, 0.6, 0.4);
  for (auto& c : f.scene.channels) c = core::ChannelParams{};  // defaults: t = x
  constexpr int kSize = 40;
  auto image = render_raw(*f.thread, f.tp, f.scene, kSize, kSize, 0);
  ASSERT_TRUE(image.ok()) << image.error().message;
  ASSERT_EQ((*image)->raw.size(), static_cast<std::size_t>(kSize * kSize));
  // The MIP image itself (white channels, luminance and alpha 1: red = t of the maximum, refined
  // around the best sample like the probe's; the raw projection is the unrefined sampled maximum).
  f.scene.view.background = glm::vec3(0.0f);
  for (std::size_t c = 1; c < f.scene.channels.size(); ++c) f.scene.channels[c].visible = false;  // red = channel 0
  auto shown = testing::render_sync(*f.thread, f.tp, f.scene, kSize, kSize);
  ASSERT_TRUE(shown.ok()) << shown.error().message;
  auto frame = make_frame_setup(f.tp.get(), f.scene, kSize, kSize);
  ASSERT_TRUE(frame.ok());
  const float scale = static_cast<float>(f.tp->channels[0]->intensity_scale());
  double worst = 0.0;
  double below_raw = 0.0;
  int lit = 0;
  for (int j = 0; j < kSize; ++j) {
    for (int i = 0; i < kSize; ++i) {
      const auto pixel = static_cast<std::size_t>(j) * kSize + i;
      auto probe = probe_pixel(*f.tp, *frame, {i + 0.5f, j + 0.5f});
      ASSERT_TRUE(probe.ok());
      const float raw = std::clamp(scale * (*image)->raw[pixel], 0.0f, 1.0f);
      const float gpu = static_cast<float>((*shown)->rgba[pixel * 4]) / 255.0f;
      const float cpu = probe->channels[0].hit ? probe->channels[0].t : 0.0f;
      worst = std::max(worst, static_cast<double>(std::abs(gpu - cpu)));
      below_raw = std::max(below_raw, static_cast<double>(raw - cpu));
      lit += gpu > 0.05f ? 1 : 0;
    }
  }
  EXPECT_GT(lit, 100);
  // GPU trilinear filtering uses 8-bit weights and the image is 8-bit: a little over one step.
  EXPECT_LT(worst, 0.02);
  EXPECT_LT(below_raw, 0.02) << "refinement only raises the sampled maximum";
}

TEST(ProbeGl, DvrHitsWhereTheGpuImageIsLit) {
  Fixture f;
  ASSERT_NE(f.thread, nullptr);
  f.scene.view.mode = core::RenderMode::kDvr;
  f.scene.view.background = glm::vec3(0.0f);
  for (std::size_t c = 1; c < f.scene.channels.size(); ++c) f.scene.channels[c].visible = false;  // red = channel 0
  core::orbit(f.scene.view.camera, -0.4, 0.3);
  for (auto& c : f.scene.channels) {
    c.low_threshold = 0.25f;  // a clear edge: dim samples are 0, visible ones bright enough to show
    c.soft_threshold = 0.0f;
    c.luminance = 2.0f;
  }
  constexpr int kSize = 40;
  auto image = testing::render_sync(*f.thread, f.tp, f.scene, kSize, kSize);
  ASSERT_TRUE(image.ok()) << image.error().message;
  auto frame = make_frame_setup(f.tp.get(), f.scene, kSize, kSize);
  ASSERT_TRUE(frame.ok());
  int mismatches = 0;
  int hits = 0;
  for (int j = 0; j < kSize; ++j) {
    for (int i = 0; i < kSize; ++i) {
      auto probe = probe_pixel(*f.tp, *frame, {i + 0.5f, j + 0.5f});
      ASSERT_TRUE(probe.ok());
      const std::size_t p = static_cast<std::size_t>(j) * kSize + i;  // both bottom-up
      const auto& rgba = (*image)->rgba;
      const bool lit = rgba[p * 4] + rgba[p * 4 + 1] + rgba[p * 4 + 2] > 0;
      hits += probe->hit ? 1 : 0;
      mismatches += probe->hit != lit ? 1 : 0;
    }
  }
  EXPECT_GT(hits, 100);
  EXPECT_LE(mismatches, kSize * kSize / 50) << "edge rays may round either way";
}

}  // namespace
}  // namespace fluocast::render
