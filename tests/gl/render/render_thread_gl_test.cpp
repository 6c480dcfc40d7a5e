// GL tests of the render thread on whatever EGL offers (llvmpipe here): the demo renders where the
// volume projects, MIP/DVR ordering, volume formats, the texture cache, bad jobs, the queue's
// latest-wins and round-robin behaviour, and a clean teardown.
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <cstdio>
#include <limits>
#include <thread>

#include "gl_test_support.hpp"
#include "gpu/gl_objects.hpp"

namespace fluocast::render {
namespace {

using testing::CapturedLog;
using testing::ImageResult;
using testing::OccupancyStep;
using testing::render_sync;
using testing::SkippingAndPlain;
using testing::small_demo;
using testing::start_thread;

class RenderThreadGl : public ::testing::Test {
 protected:
  void SetUp() override {
    log_ = std::make_shared<CapturedLog>();
    thread_ = start_thread(log_);
    ASSERT_NE(thread_, nullptr);
    dataset_ = small_demo();
    auto tp = dataset_->timepoint(0);
    ASSERT_TRUE(tp.ok());
    timepoint_ = tp.value();
  }
  void TearDown() override {
    if (thread_) {
      EXPECT_EQ(thread_->stats().gl_errors, 0u);
    }
    thread_.reset();
    EXPECT_FALSE(log_->contains("GL error")) << "KHR_debug reported an error";
  }
  core::Scene scene(double aspect = 1.0, core::Projection projection = core::Projection::kOrthographic) const {
    return make_default_scene(dataset_->info(), aspect, core::StandardView::kTop, projection);
  }

  std::shared_ptr<CapturedLog> log_;
  std::unique_ptr<RenderThread> thread_;
  std::shared_ptr<core::Dataset> dataset_;
  std::shared_ptr<const core::Timepoint> timepoint_;
};

TEST_F(RenderThreadGl, ReportsTheGlRendererOnce) {
  EXPECT_FALSE(thread_->gpu_info().renderer.empty());
  EXPECT_FALSE(thread_->gpu_info().version.empty());
  EXPECT_TRUE(thread_->gpu_info().platform == "device" || thread_->gpu_info().platform == "surfaceless");
  EXPECT_TRUE(log_->contains(thread_->gpu_info().renderer));
}

TEST_F(RenderThreadGl, DemoHasContentWhereTheBoxProjectsAndBackgroundElsewhere) {
  core::Scene s = scene();
  s.revision = 42;
  s.view.background = {0.2f, 0.4f, 0.6f};
  s.view.camera.ortho_height_um *= 2.0;  // the box covers the middle half of the image
  const int size = 64;
  auto image = render_sync(*thread_, timepoint_, s, size, size);
  ASSERT_TRUE(image.ok()) << image.error().message;
  const RenderedImage& img = *image.value();
  EXPECT_EQ(img.width, size);
  EXPECT_EQ(img.height, size);
  EXPECT_TRUE(img.bottom_up);
  EXPECT_EQ(img.scene_revision, 42u);
  EXPECT_GT(img.render_ms, 0.0);
  ASSERT_EQ(img.rgba.size(), std::size_t{size} * size * 4);
  // The box spans pixels [size/4, 3 size/4) on both axes (ortho height = 2 x box height, square box).
  double inside_sum = 0.0;
  int inside = 0;
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * size + x;
      const bool in = x >= size / 4 && x < 3 * size / 4 && y >= size / 4 && y < 3 * size / 4;
      const bool edge = std::abs(x - size / 4) <= 1 || std::abs(x - 3 * size / 4) <= 1 ||
                        std::abs(y - size / 4) <= 1 || std::abs(y - 3 * size / 4) <= 1;
      if (edge) continue;
      if (in) {
        inside_sum += std::abs(img.rgba[p * 4] - 51) + std::abs(img.rgba[p * 4 + 1] - 102) + std::abs(img.rgba[p * 4 + 2] - 153);
        ++inside;
      } else {
        ASSERT_EQ(img.rgba[p * 4 + 0], 51) << x << "," << y;
        ASSERT_EQ(img.rgba[p * 4 + 1], 102) << x << "," << y;
        ASSERT_EQ(img.rgba[p * 4 + 2], 153) << x << "," << y;
        ASSERT_EQ(img.rgba[p * 4 + 3], 255);
      }
    }
  }
  EXPECT_GT(inside_sum / inside, 30.0) << "the volume should differ from the background where it projects";
}

TEST_F(RenderThreadGl, MipIsAtLeastAsBrightAsDvr) {
  core::Scene s = scene();
  const int size = 48;
  s.view.mode = core::RenderMode::kDvr;
  auto dvr = render_sync(*thread_, timepoint_, s, size, size);
  s.view.mode = core::RenderMode::kMip;
  auto mip = render_sync(*thread_, timepoint_, s, size, size);
  ASSERT_TRUE(dvr.ok() && mip.ok());
  double dvr_sum = 0.0;
  double mip_sum = 0.0;
  for (std::size_t i = 0; i < dvr.value()->rgba.size(); ++i) {
    if (i % 4 == 3) continue;
    // Per channel value: MIP emits the maximum t, DVR at most that (Σ T·α·t <= max t).
    ASSERT_GE(static_cast<int>(mip.value()->rgba[i]) + 1, static_cast<int>(dvr.value()->rgba[i])) << "byte " << i;
    dvr_sum += dvr.value()->rgba[i];
    mip_sum += mip.value()->rgba[i];
  }
  EXPECT_GT(mip_sum, dvr_sum * 1.2);
}

// The same pattern stored as u8, as 12-bit u16 and as f32 renders the same: the SPEC §1 scale
// brings every type to the [0,1] intensity axis.
TEST_F(RenderThreadGl, StorageTypesShareOneIntensityAxis) {
  const glm::ivec3 dims{16, 16, 8};
  auto make = [&](core::DataType type) {
    auto v = std::make_shared<core::Volume>(dims, type, glm::dvec3(1.0, 1.0, 2.0));
    for (int z = 0; z < dims.z; ++z)
      for (int y = 0; y < dims.y; ++y)
        for (int x = 0; x < dims.x; ++x) {
          const int level = (x * 13 + y * 7 + z * 29) % 256;  // 0..255
          const std::size_t i = v->index(x, y, z);
          if (type == core::DataType::kU8) v->as<std::uint8_t>()[i] = static_cast<std::uint8_t>(level);
          if (type == core::DataType::kU16) v->as<std::uint16_t>()[i] = static_cast<std::uint16_t>(level * 4095 / 255);
          if (type == core::DataType::kF32) v->as<float>()[i] = static_cast<float>(level) * 0.37f;
        }
    v->compute_range();
    auto tp = std::make_shared<core::Timepoint>();
    tp->channels.push_back(v);
    return std::shared_ptr<const core::Timepoint>(tp);
  };
  core::Scene s;
  s.channels.resize(1);
  s.view.mode = core::RenderMode::kMip;
  s.view.camera = core::standard_camera(core::StandardView::kTop, {16, 16, 16}, 1.0, core::Projection::kOrthographic);
  std::vector<std::vector<std::uint8_t>> images;
  for (auto type : {core::DataType::kU8, core::DataType::kU16, core::DataType::kF32}) {
    auto image = render_sync(*thread_, make(type), s, 32, 32);
    ASSERT_TRUE(image.ok()) << image.error().message;
    images.push_back(image.value()->rgba);
  }
  double mean = 0.0;
  for (std::size_t i = 0; i < images[0].size(); ++i) mean += images[0][i];
  EXPECT_GT(mean / images[0].size(), 100.0) << "12-bit and float data must not render dark";
  for (int k = 1; k < 3; ++k) {
    for (std::size_t i = 0; i < images[0].size(); ++i) {
      ASSERT_LE(std::abs(int(images[0][i]) - int(images[static_cast<std::size_t>(k)][i])), 2) << "type " << k << " byte " << i;
    }
  }
}

TEST_F(RenderThreadGl, ChannelMixModesDifferWhereChannelsOverlap) {
  core::Scene s = scene();
  std::vector<std::vector<std::uint8_t>> images;
  for (auto mix : {core::ChannelMix::kDepth, core::ChannelMix::kComposite, core::ChannelMix::kLayered}) {
    s.view.channel_mix = mix;
    auto image = render_sync(*thread_, timepoint_, s, 32, 32);
    ASSERT_TRUE(image.ok()) << image.error().message;
    images.push_back(image.value()->rgba);
  }
  EXPECT_NE(images[0], images[1]);
  EXPECT_NE(images[1], images[2]);
  // Composite adds whole channel images: at least as bright as layered's "over" everywhere.
  for (std::size_t i = 0; i < images[1].size(); ++i) ASSERT_GE(images[1][i] + 1, images[2][i]) << i;
  // With one visible channel the three modes agree.
  for (std::size_t c = 1; c < s.channels.size(); ++c) s.channels[c].visible = false;
  std::vector<std::vector<std::uint8_t>> single;
  for (auto mix : {core::ChannelMix::kDepth, core::ChannelMix::kComposite, core::ChannelMix::kLayered}) {
    s.view.channel_mix = mix;
    auto image = render_sync(*thread_, timepoint_, s, 32, 32);
    ASSERT_TRUE(image.ok());
    single.push_back(image.value()->rgba);
  }
  for (std::size_t i = 0; i < single[0].size(); ++i) {
    ASSERT_LE(std::abs(single[0][i] - single[1][i]), 1) << i;
    ASSERT_EQ(single[1][i], single[2][i]) << i;
  }
}

TEST_F(RenderThreadGl, ToneParametersAreValidated) {
  core::Scene s = scene();
  s.view.tone.luminance = 2.0f;  // f(L) = 1/(2 - L) is unbounded at 2
  auto r = render_sync(*thread_, timepoint_, s, 8, 8);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
  s = scene();
  s.channels[2].tone.gamma = 0.0f;
  EXPECT_FALSE(render_sync(*thread_, timepoint_, s, 8, 8).ok());
}

TEST_F(RenderThreadGl, AnUnchangedSceneIsNotRenderedAgain) {
  core::Scene s = scene();
  s.revision = 1;
  auto first = render_sync(*thread_, timepoint_, s, 24, 24, /*key=*/7);
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(thread_->stats().frames_reused, 0u);
  s.revision = 2;  // a new revision with the same content (e.g. a repeated camera message)
  auto second = render_sync(*thread_, timepoint_, s, 24, 24, 7);
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(thread_->stats().frames_reused, 1u);
  EXPECT_EQ(second.value()->scene_revision, 2u);
  EXPECT_EQ(second.value()->rgba, first.value()->rgba);
  EXPECT_NE(second.value().get(), first.value().get()) << "a copy: the first image may still be in use";
  // The reused frame equals a fresh render of the same scene (another key renders it anew).
  auto fresh = render_sync(*thread_, timepoint_, s, 24, 24, 8);
  ASSERT_TRUE(fresh.ok());
  EXPECT_EQ(thread_->stats().frames_reused, 1u);
  EXPECT_EQ(fresh.value()->rgba, second.value()->rgba);
  // Any change that matters renders again: camera, size, timepoint; and forget() drops the memory.
  core::orbit(s.view.camera, 0.1, 0.0);
  ASSERT_TRUE(render_sync(*thread_, timepoint_, s, 24, 24, 7).ok());
  ASSERT_TRUE(render_sync(*thread_, timepoint_, s, 24, 20, 7).ok());
  auto copy = std::make_shared<core::Timepoint>(*timepoint_);
  ASSERT_TRUE(render_sync(*thread_, copy, s, 24, 20, 7).ok());
  EXPECT_EQ(thread_->stats().frames_reused, 1u);
  thread_->forget(7);
  ASSERT_TRUE(render_sync(*thread_, copy, s, 24, 20, 7).ok());
  EXPECT_EQ(thread_->stats().frames_reused, 1u);
}

TEST_F(RenderThreadGl, ClippingPlanesCutTheVolume) {
  core::Scene s = scene();
  s.view.mode = core::RenderMode::kMip;
  s.view.clip.low.x = 0.5f;  // keep the +x half: the right half of the top view
  const int size = 32;
  auto image = render_sync(*thread_, timepoint_, s, size, size);
  ASSERT_TRUE(image.ok()) << image.error().message;
  long left = 0;
  long right = 0;
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * size + x;
      const int v = image.value()->rgba[p * 4] + image.value()->rgba[p * 4 + 1] + image.value()->rgba[p * 4 + 2];
      // The default top view frames the box with a 10% margin: columns < 14 are x < 0.
      if (x < 14) left += v;
      if (x > 17) right += v;
    }
  }
  EXPECT_EQ(left, 0);
  EXPECT_GT(right, 1000);
  core::Scene bad = s;
  bad.view.clip.low.y = 0.8f;
  bad.view.clip.high.y = 0.2f;
  auto refused = render_sync(*thread_, timepoint_, bad, size, size);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, core::ErrorCode::kInvalidArgument);
  core::Scene empty_slab = s;
  empty_slab.view.clip.low.z = 0.5f;
  empty_slab.view.clip.high.z = 0.5f;  // zero thickness: nothing left, background only
  auto nothing = render_sync(*thread_, timepoint_, empty_slab, size, size);
  ASSERT_TRUE(nothing.ok());
  for (std::size_t p = 0; p < std::size_t{size} * size; ++p) ASSERT_EQ(nothing.value()->rgba[p * 4], 0);
}

TEST_F(RenderThreadGl, UploadsEachTimepointOnceAndEvictsItWhenGone) {
  core::Scene s = scene();
  ASSERT_TRUE(render_sync(*thread_, timepoint_, s, 16, 16).ok());
  ASSERT_TRUE(render_sync(*thread_, timepoint_, s, 16, 16).ok());
  EXPECT_EQ(thread_->stats().texture_uploads, 3u);
  EXPECT_EQ(thread_->stats().texture_bytes, 3u * 48 * 48 * 16 * 2);
  // A copy is a different Timepoint: uploaded once more; the first one goes once released.
  auto copy = std::make_shared<core::Timepoint>(*timepoint_);
  std::weak_ptr<const core::Timepoint> first = timepoint_;
  timepoint_.reset();
  dataset_.reset();
  ASSERT_TRUE(first.expired());
  ASSERT_TRUE(render_sync(*thread_, copy, s, 16, 16).ok());
  EXPECT_EQ(thread_->stats().texture_uploads, 6u);
  EXPECT_EQ(thread_->stats().texture_evictions, 1u);
  EXPECT_EQ(thread_->stats().texture_bytes, 3u * 48 * 48 * 16 * 2);
}

TEST_F(RenderThreadGl, HiddenAndTransparentChannelsAreSkipped) {
  core::Scene s = scene();
  s.view.mode = core::RenderMode::kMip;
  auto all = render_sync(*thread_, timepoint_, s, 32, 32);
  ASSERT_TRUE(all.ok());
  s.channels[1].visible = false;
  s.channels[2].alpha = 0.0f;
  const auto before = thread_->stats().channels_skipped;
  auto one = render_sync(*thread_, timepoint_, s, 32, 32);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(thread_->stats().channels_skipped, before + 2);
  // Only channel 0 (green, 488 nm) is left: no red or blue contributions anywhere.
  long red_blue = 0;
  for (std::size_t p = 0; p < 32 * 32; ++p) red_blue += one.value()->rgba[p * 4] + one.value()->rgba[p * 4 + 2];
  EXPECT_EQ(red_blue, 0);
  EXPECT_NE(one.value()->rgba, all.value()->rgba);
}

TEST_F(RenderThreadGl, BadJobsGetErrorsAndTheThreadKeepsWorking) {
  const core::Scene good = scene();
  auto expect_error = [&](std::shared_ptr<const core::Timepoint> tp, const core::Scene& s, int w, int h,
                          core::ErrorCode code, const char* what) {
    auto r = render_sync(*thread_, std::move(tp), s, w, h);
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_EQ(r.error().code, code) << what << ": " << r.error().message;
    EXPECT_FALSE(r.error().message.empty());
  };
  expect_error(timepoint_, good, 0, 16, core::ErrorCode::kInvalidArgument, "zero width");
  expect_error(timepoint_, good, 16, -3, core::ErrorCode::kInvalidArgument, "negative height");
  expect_error(timepoint_, good, 100000, 100000, core::ErrorCode::kInvalidArgument, "huge");
  expect_error(nullptr, good, 16, 16, core::ErrorCode::kInvalidArgument, "no timepoint");
  expect_error(std::make_shared<core::Timepoint>(), good, 16, 16, core::ErrorCode::kInvalidArgument, "empty timepoint");
  core::Scene fewer = good;
  fewer.channels.pop_back();
  expect_error(timepoint_, fewer, 16, 16, core::ErrorCode::kInvalidArgument, "channel count mismatch");
  core::Scene nan = good;
  nan.channels[0].gamma = std::numeric_limits<float>::quiet_NaN();
  expect_error(timepoint_, nan, 16, 16, core::ErrorCode::kInvalidArgument, "NaN gamma");
  core::Scene bad_step = good;
  bad_step.view.sample_distance_voxels = 0.0f;
  expect_error(timepoint_, bad_step, 16, 16, core::ErrorCode::kInvalidArgument, "zero step");
  auto mismatched = std::make_shared<core::Timepoint>(*timepoint_);
  mismatched->channels[1] = std::make_shared<core::Volume>(glm::ivec3{8, 8, 8}, core::DataType::kU8);
  expect_error(mismatched, good, 16, 16, core::ErrorCode::kInvalidArgument, "channel dims differ");

  auto ok = render_sync(*thread_, timepoint_, good, 16, 16);
  EXPECT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ(thread_->stats().failed, 9u);
}

// Holds the render thread inside on_done of a first job so the test controls what is pending.
struct Gate {
  std::mutex mutex;
  std::condition_variable cv;
  bool entered = false;
  bool released = false;
  void enter_and_wait() {
    std::unique_lock lock(mutex);
    entered = true;
    cv.notify_all();
    cv.wait(lock, [&] { return released; });
  }
  void wait_entered() {
    std::unique_lock lock(mutex);
    cv.wait(lock, [&] { return entered; });
  }
  void release() {
    std::lock_guard lock(mutex);
    released = true;
    cv.notify_all();
  }
};

struct Completion {
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> done;  // (key, revision)
  void add(std::uint64_t key, std::uint64_t revision) {
    std::lock_guard lock(mutex);
    done.emplace_back(key, revision);
    cv.notify_all();
  }
  bool wait_for(std::size_t n) {
    std::unique_lock lock(mutex);
    return cv.wait_for(lock, std::chrono::seconds(60), [&] { return done.size() >= n; });
  }
};

TEST_F(RenderThreadGl, NewerJobsReplacePendingOnesAndKeysAreServedRoundRobin) {
  auto gate = std::make_shared<Gate>();
  auto completion = std::make_shared<Completion>();
  auto job = [&](std::uint64_t key, std::uint64_t revision, bool hold) {
    RenderJob j;
    j.timepoint = timepoint_;
    j.scene = scene();
    j.scene.revision = revision;
    j.width = 8;
    j.height = 8;
    j.on_done = [gate, completion, key, hold](ImageResult r) {
      ASSERT_TRUE(r.ok());
      if (hold) gate->enter_and_wait();
      completion->add(key, r.value()->scene_revision);
    };
    return j;
  };
  thread_->submit(0, job(0, 1, true));
  gate->wait_entered();
  // The thread is busy: queue three revisions for key 5 and one each for keys 3 and 9.
  thread_->submit(5, job(5, 10, false));
  thread_->submit(3, job(3, 30, false));
  thread_->submit(5, job(5, 11, false));
  thread_->submit(9, job(9, 90, false));
  thread_->submit(5, job(5, 12, false));
  thread_->submit(7, job(7, 70, false));
  thread_->forget(7);
  gate->release();
  ASSERT_TRUE(completion->wait_for(4));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::lock_guard lock(completion->mutex);
  ASSERT_EQ(completion->done.size(), 4u);
  // Only the newest revision of key 5; key 7 was forgotten; order continues after key 0.
  const std::vector<std::pair<std::uint64_t, std::uint64_t>> expected{{0, 1}, {3, 30}, {5, 12}, {9, 90}};
  EXPECT_EQ(completion->done, expected);
  EXPECT_EQ(thread_->stats().replaced, 2u);
}

TEST_F(RenderThreadGl, ABusyKeyDoesNotStarveAnother) {
  // Key 1 resubmits from its own on_done (an orbiting client); key 2 submits once.
  std::atomic<int> busy_frames{0};
  auto other_done = std::make_shared<std::promise<int>>();
  auto other_future = other_done->get_future();
  std::function<void(ImageResult)> resubmit;
  RenderThread* thread = thread_.get();
  auto tp = timepoint_;
  const core::Scene s = scene();
  auto make_busy = [&, tp, s](std::uint64_t rev) {
    RenderJob j;
    j.timepoint = tp;
    j.scene = s;
    j.scene.revision = rev;
    core::orbit(j.scene.view.camera, 0.05 * static_cast<double>(rev), 0.0);  // a new frame each time
    j.width = 8;
    j.height = 8;
    j.on_done = resubmit;
    return j;
  };
  std::atomic<bool> stop{false};
  resubmit = [&, thread](ImageResult) {
    const int n = ++busy_frames;
    if (!stop && n < 50) thread->submit(1, make_busy(static_cast<std::uint64_t>(n)));
  };
  thread_->submit(1, make_busy(0));
  RenderJob other;
  other.timepoint = timepoint_;
  other.scene = s;
  other.width = 8;
  other.height = 8;
  other.on_done = [other_done, &busy_frames](ImageResult r) { other_done->set_value(r.ok() ? busy_frames.load() : -1); };
  thread_->submit(2, std::move(other));
  ASSERT_EQ(other_future.wait_for(std::chrono::seconds(60)), std::future_status::ready);
  const int busy_before_other = other_future.get();
  stop = true;
  EXPECT_GE(busy_before_other, 0);
  EXPECT_LE(busy_before_other, 3) << "key 2 waited behind key 1's frames";
  thread_.reset();  // join before `resubmit` and friends go out of scope
}

// Empty-space skipping: with thresholds that make most of the demo transparent, many samples are
// skipped, and the image equals the one rendered without skipping.
TEST(EmptySpaceSkipping, SkipsSamplesAndKeepsTheImage) {
  SkippingAndPlain threads;
  ASSERT_TRUE(threads.skipping && threads.plain);
  auto& skipping = threads.skipping;
  auto& plain = threads.plain;
  auto& log = threads.log;
  auto dataset = small_demo();
  auto tp = dataset->timepoint(0).value();
  for (core::RenderMode mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    for (bool invert : {false, true}) {
      core::Scene s = make_default_scene(dataset->info(), 1.0);
      core::orbit(s.view.camera, 0.4, 0.7);
      s.view.mode = mode;
      for (auto& ch : s.channels) {
        ch.low_threshold = 0.3f;
        ch.soft_threshold = 0.05f;
      }
      s.channels[1].invert = invert;
      s.channels[2].offset_low = 0.5f;  // below o_low t is 0: skippable too
      const auto before = skipping->stats().samples_skipped;
      auto a = render_sync(*skipping, tp, s, 40, 40);
      auto b = render_sync(*plain, tp, s, 40, 40);
      ASSERT_TRUE(a.ok() && b.ok());
      const auto skipped = skipping->stats().samples_skipped - before;
      std::printf("[skip] %s invert=%d: %llu samples skipped\n", mode == core::RenderMode::kMip ? "mip" : "dvr", invert,
                  static_cast<unsigned long long>(skipped));
      if (!invert) {
        EXPECT_GT(skipped, 2000u);
      }
      EXPECT_EQ(a.value()->rgba, b.value()->rgba);
    }
  }
  // At the SPEC defaults (no threshold) the noisy demo has no empty brick: nothing is skipped.
  core::Scene defaults = make_default_scene(dataset->info(), 1.0);
  const auto before = skipping->stats().samples_skipped;
  ASSERT_TRUE(render_sync(*skipping, tp, defaults, 16, 16).ok());
  EXPECT_EQ(skipping->stats().samples_skipped, before);
  EXPECT_EQ(skipping->stats().gl_errors, 0u);
  EXPECT_FALSE(log->contains("GL error"));
}

// The occupancy grid depends on the volume, the visibility part of each transfer function and the
// step, not on the camera: orbiting reuses it (and its texture), a threshold change rebuilds it,
// a colour change does not; every frame equals the frame rendered without skipping.
TEST(EmptySpaceSkipping, CameraMovesReuseTheOccupancyGrid) {
  SkippingAndPlain threads;
  ASSERT_TRUE(threads.skipping && threads.plain);
  auto& skipping = threads.skipping;
  auto& plain = threads.plain;
  auto& log = threads.log;
  auto dataset = small_demo();
  auto tp = dataset->timepoint(0).value();
  core::Scene s = make_default_scene(dataset->info(), 1.0);
  core::orbit(s.view.camera, 0.4, 0.7);
  for (auto& ch : s.channels) {
    ch.low_threshold = 0.3f;
    ch.soft_threshold = 0.05f;
  }
  const std::vector<OccupancyStep> steps = {
      {"first frame", [](core::Scene&) {}, true},
      {"orbit", [](core::Scene& x) { core::orbit(x.view.camera, 0.3, 0.1); }, false},
      {"orbit again", [](core::Scene& x) { core::orbit(x.view.camera, -0.2, 0.2); }, false},
      {"colour", [](core::Scene& x) { x.channels[0].color = glm::vec3(0.2f, 0.9f, 0.4f); }, false},
      {"threshold", [](core::Scene& x) { x.channels[0].low_threshold = 0.45f; }, true},
      {"orbit after the threshold", [](core::Scene& x) { core::orbit(x.view.camera, 0.25, 0.0); }, false},
  };
  for (const OccupancyStep& step : steps) {
    step.change(s);
    ++s.revision;
    const RenderStats before = skipping->stats();
    auto a = render_sync(*skipping, tp, s, 40, 40);
    auto b = render_sync(*plain, tp, s, 40, 40);
    ASSERT_TRUE(a.ok() && b.ok()) << step.name;
    const RenderStats after = skipping->stats();
    EXPECT_EQ(after.occupancy_builds - before.occupancy_builds, step.rebuilds ? 1u : 0u) << step.name;
    EXPECT_EQ(after.occupancy_reuses - before.occupancy_reuses, step.rebuilds ? 0u : 1u) << step.name;
    EXPECT_GT(after.samples_skipped - before.samples_skipped, 1000u) << step.name << ": the kept grid still skips";
    EXPECT_EQ(a.value()->rgba, b.value()->rgba) << step.name;
  }
  EXPECT_EQ(plain->stats().occupancy_builds, 0u);
  EXPECT_EQ(skipping->stats().gl_errors, 0u);
  EXPECT_FALSE(log->contains("GL error"));
}

TEST(RenderThreadTeardown, LeavesNoGlObjectsBehind) {
  {
    auto log = std::make_shared<CapturedLog>();
    auto thread = start_thread(log);
    ASSERT_NE(thread, nullptr);
    auto dataset = small_demo();
    auto tp = dataset->timepoint(0);
    ASSERT_TRUE(tp.ok());
    core::Scene s = make_default_scene(dataset->info(), 1.0);
    for (int size : {8, 12, 16, 20, 24, 28}) {  // more sizes than the target cache holds
      ASSERT_TRUE(render_sync(*thread, tp.value(), s, size, size).ok());
    }
    s.channels[0].shading = true;  // the gradient variant too
    ASSERT_TRUE(render_sync(*thread, tp.value(), s, 8, 8).ok());
    // Jobs still pending at shutdown are dropped, not crashed on.
    for (int i = 0; i < 4; ++i) {
      RenderJob j;
      j.timepoint = tp.value();
      j.scene = s;
      j.width = 16;
      j.height = 16;
      j.on_done = [](ImageResult) {};
      thread->submit(static_cast<std::uint64_t>(100 + i), std::move(j));
    }
    EXPECT_EQ(thread->stats().gl_errors, 0u);
  }
  EXPECT_EQ(gpu::live_gl_objects(), 0);
}

TEST(RenderThreadTeardown, FullQueueRefusesNewKeys) {
  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions options;
  options.max_pending_keys = 1;
  auto thread = start_thread(log, options);
  ASSERT_NE(thread, nullptr);
  auto gate = std::make_shared<Gate>();
  auto dataset = small_demo();
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  const core::Scene s = make_default_scene(dataset->info(), 1.0);
  auto job = [&](std::function<void(ImageResult)> done) {
    RenderJob j;
    j.timepoint = tp.value();
    j.scene = s;
    j.width = 8;
    j.height = 8;
    j.on_done = std::move(done);
    return j;
  };
  thread->submit(1, job([gate](ImageResult) { gate->enter_and_wait(); }));
  gate->wait_entered();
  thread->submit(2, job([](ImageResult) {}));
  std::optional<core::ErrorCode> refused;
  thread->submit(3, job([&](ImageResult r) { refused = r.ok() ? core::ErrorCode::kInternal : r.error().code; }));
  ASSERT_TRUE(refused.has_value()) << "a refusal is reported at once";
  EXPECT_EQ(*refused, core::ErrorCode::kResourceExhausted);
  gate->release();
}

}  // namespace
}  // namespace fluocast::render
