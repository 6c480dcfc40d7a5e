// GL tests of compute work on the render thread: slices run there with the context current and in
// order per key, frames interleave with a long job, errors and cancellation (of a key's jobs or of
// one job by id) reach on_done, the per-key bound refuses at once, and a key's resources are
// destroyed on the GL thread when the key is forgotten.
#include <EGL/egl.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <future>
#include <mutex>
#include <thread>
#include <vector>

#include "gl_test_support.hpp"
#include "render/compute.hpp"

namespace fluocast::render {
namespace {

using namespace std::chrono_literals;
using testing::CapturedLog;
using testing::render_sync;
using testing::small_demo;
using testing::start_thread;

// Records where it was destroyed: on which thread and whether a GL context was current.
class ProbeResource final : public GpuResource {
 public:
  struct Record {
    std::mutex mutex;
    std::thread::id destroyed_on;
    bool context_current = false;
    bool destroyed = false;
  };
  explicit ProbeResource(std::shared_ptr<Record> record) : record_(std::move(record)) {}
  ~ProbeResource() override {
    std::lock_guard lock(record_->mutex);
    record_->destroyed_on = std::this_thread::get_id();
    record_->context_current = eglGetCurrentContext() != EGL_NO_CONTEXT;
    record_->destroyed = true;
  }
  int slices = 0;

 private:
  std::shared_ptr<Record> record_;
};

ComputeJob counting_job(int slices_needed, std::shared_ptr<std::vector<int>> order, int tag,
                        std::promise<core::Status>* done) {
  auto remaining = std::make_shared<int>(slices_needed);
  ComputeJob job;
  job.slice = [remaining, order, tag](ComputeContext&) -> core::Result<bool> {
    order->push_back(tag);  // render thread only
    return --*remaining <= 0;
  };
  job.on_done = [done](core::Status status) { done->set_value(status); };
  return job;
}

bool wait_for(std::future<core::Status>& f, std::chrono::seconds timeout = 30s) {
  return f.wait_for(timeout) == std::future_status::ready;
}

class ComputeGl : public ::testing::Test {
 protected:
  void SetUp() override {
    log_ = std::make_shared<CapturedLog>();
    thread_ = start_thread(log_);
    ASSERT_NE(thread_, nullptr);
  }
  void TearDown() override {
    if (thread_) {
      EXPECT_EQ(thread_->stats().gl_errors, 0u);
    }
  }
  std::shared_ptr<CapturedLog> log_;
  std::unique_ptr<RenderThread> thread_;
};

TEST_F(ComputeGl, SlicesRunOnTheGlThreadUntilDoneAndJobsOfAKeyRunInOrder) {
  auto order = std::make_shared<std::vector<int>>();
  std::promise<core::Status> first, second;
  auto f1 = first.get_future();
  auto f2 = second.get_future();
  thread_->submit_compute(7, counting_job(3, order, 1, &first));
  thread_->submit_compute(7, counting_job(2, order, 2, &second));
  ASSERT_TRUE(wait_for(f1));
  ASSERT_TRUE(wait_for(f2));
  EXPECT_TRUE(f1.get().ok());
  EXPECT_TRUE(f2.get().ok());
  EXPECT_EQ(*order, (std::vector<int>{1, 1, 1, 2, 2}));
  const auto stats = thread_->stats();
  EXPECT_EQ(stats.compute_slices, 5u);
  EXPECT_EQ(stats.compute_jobs_done, 2u);
}

TEST_F(ComputeGl, ContextGivesShadersAndChannelTexturesAndKeepsResources) {
  auto dataset = small_demo();
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  auto record = std::make_shared<ProbeResource::Record>();
  std::promise<core::Status> done;
  auto f = done.get_future();
  std::atomic<std::uint64_t> seen_key{0};
  std::atomic<GLuint> texture{0};
  std::atomic<int> slices_seen_by_resource{0};
  ComputeJob job;
  auto timepoint = tp.value();
  job.slice = [&, timepoint](ComputeContext& ctx) -> core::Result<bool> {
    seen_key = ctx.key();
    if (eglGetCurrentContext() == EGL_NO_CONTEXT) return core::make_error(core::ErrorCode::kGpu, "no context");
    auto id = ctx.channel_texture(timepoint, 0);
    if (!id) return id.error();
    texture = id.value();
    if (ctx.channel_texture(timepoint, 99).ok()) return core::make_error(core::ErrorCode::kInternal, "bad channel accepted");
    auto* probe = static_cast<ProbeResource*>(ctx.resource("probe"));
    if (probe == nullptr) {
      ctx.put_resource("probe", std::make_unique<ProbeResource>(record));
      probe = static_cast<ProbeResource*>(ctx.resource("probe"));
    }
    ++probe->slices;
    slices_seen_by_resource = probe->slices;
    return probe->slices == 3;
  };
  job.on_done = [&done](core::Status s) { done.set_value(s); };
  thread_->submit_compute(11, std::move(job));
  ASSERT_TRUE(wait_for(f));
  auto status = f.get();
  ASSERT_TRUE(status.ok()) << status.error().message;
  EXPECT_EQ(seen_key.load(), 11u);
  EXPECT_NE(texture.load(), 0u);
  EXPECT_EQ(slices_seen_by_resource.load(), 3);  // the resource survived between slices
  EXPECT_GE(thread_->stats().texture_uploads, 1u);
  {
    std::lock_guard lock(record->mutex);
    EXPECT_FALSE(record->destroyed);  // kept after the job for the key's later jobs
  }
  // Forgetting the key destroys its resources on the render thread, with the context current.
  thread_->forget(11);
  std::promise<core::Status> other;
  auto fo = other.get_future();
  thread_->submit_compute(12, counting_job(1, std::make_shared<std::vector<int>>(), 0, &other));
  ASSERT_TRUE(wait_for(fo));
  std::lock_guard lock(record->mutex);
  EXPECT_TRUE(record->destroyed);
  EXPECT_NE(record->destroyed_on, std::this_thread::get_id());
  EXPECT_TRUE(record->context_current);
}

TEST_F(ComputeGl, ErrorsAndExceptionsEndTheJobWithTheirMessage) {
  std::promise<core::Status> failed, threw;
  auto f1 = failed.get_future();
  auto f2 = threw.get_future();
  ComputeJob bad;
  bad.slice = [](ComputeContext&) -> core::Result<bool> {
    return core::make_error(core::ErrorCode::kInvalidArgument, "stroke outside the volume");
  };
  bad.on_done = [&failed](core::Status s) { failed.set_value(s); };
  ComputeJob throwing;
  throwing.slice = [](ComputeContext&) -> core::Result<bool> { throw std::runtime_error("boom"); };
  throwing.on_done = [&threw](core::Status s) { threw.set_value(s); };
  thread_->submit_compute(1, std::move(bad));
  thread_->submit_compute(2, std::move(throwing));
  ASSERT_TRUE(wait_for(f1));
  ASSERT_TRUE(wait_for(f2));
  auto s1 = f1.get();
  auto s2 = f2.get();
  ASSERT_FALSE(s1.ok());
  EXPECT_EQ(s1.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(s1.error().message, "stroke outside the volume");
  ASSERT_FALSE(s2.ok());
  EXPECT_EQ(s2.error().code, core::ErrorCode::kInternal);
  // The thread still works afterwards.
  std::promise<core::Status> ok;
  auto f3 = ok.get_future();
  thread_->submit_compute(3, counting_job(1, std::make_shared<std::vector<int>>(), 0, &ok));
  ASSERT_TRUE(wait_for(f3));
  EXPECT_TRUE(f3.get().ok());
}

TEST_F(ComputeGl, CancelEndsRunningAndQueuedJobsWithCancelled) {
  std::atomic<int> slices{0};
  std::promise<core::Status> running, queued;
  auto f1 = running.get_future();
  auto f2 = queued.get_future();
  ComputeJob endless;
  endless.slice = [&slices](ComputeContext&) -> core::Result<bool> {
    ++slices;
    std::this_thread::sleep_for(1ms);
    return false;
  };
  endless.on_done = [&running](core::Status s) { running.set_value(s); };
  thread_->submit_compute(5, std::move(endless));
  thread_->submit_compute(5, counting_job(1, std::make_shared<std::vector<int>>(), 0, &queued));
  while (slices.load() < 3) std::this_thread::sleep_for(1ms);
  thread_->cancel_compute(5);
  ASSERT_TRUE(wait_for(f1));
  ASSERT_TRUE(wait_for(f2));
  auto s1 = f1.get();
  auto s2 = f2.get();
  ASSERT_FALSE(s1.ok());
  EXPECT_EQ(s1.error().code, core::ErrorCode::kCancelled);
  ASSERT_FALSE(s2.ok());
  EXPECT_EQ(s2.error().code, core::ErrorCode::kCancelled);
  EXPECT_EQ(thread_->stats().compute_jobs_cancelled, 2u);
}

TEST_F(ComputeGl, CancellingOneJobByIdLeavesTheKeysOtherJobsRunning) {
  std::atomic<int> slices{0};
  std::promise<core::Status> running, queued, after;
  auto f_running = running.get_future();
  auto f_queued = queued.get_future();
  auto f_after = after.get_future();
  ComputeJob endless;
  endless.id = 7;
  endless.slice = [&slices](ComputeContext&) -> core::Result<bool> {
    ++slices;
    std::this_thread::sleep_for(1ms);
    return slices.load() >= 400;  // ends by itself unless cancelled first
  };
  endless.on_done = [&running](core::Status s) { running.set_value(s); };
  auto order = std::make_shared<std::vector<int>>();
  ComputeJob second = counting_job(2, order, 1, &queued);
  second.id = 8;
  ComputeJob third = counting_job(1, order, 2, &after);
  third.id = 9;
  thread_->submit_compute(5, std::move(endless));
  thread_->submit_compute(5, std::move(second));
  thread_->submit_compute(5, std::move(third));
  while (slices.load() < 3) std::this_thread::sleep_for(1ms);
  thread_->cancel_compute_job(5, 8);   // queued behind the running one
  thread_->cancel_compute_job(5, 0);   // id 0 names nothing
  thread_->cancel_compute_job(6, 7);   // another key's id space
  thread_->cancel_compute_job(5, 7);   // the running one: no further slice
  ASSERT_TRUE(wait_for(f_running));
  ASSERT_TRUE(wait_for(f_queued));
  ASSERT_TRUE(wait_for(f_after));
  auto s_running = f_running.get();
  auto s_queued = f_queued.get();
  ASSERT_FALSE(s_running.ok());
  EXPECT_EQ(s_running.error().code, core::ErrorCode::kCancelled);
  EXPECT_LT(slices.load(), 400);
  ASSERT_FALSE(s_queued.ok());
  EXPECT_EQ(s_queued.error().code, core::ErrorCode::kCancelled);
  EXPECT_TRUE(f_after.get().ok());                   // the third job still ran to its end
  EXPECT_EQ(*order, (std::vector<int>{2}));         // and the cancelled one never sliced
  EXPECT_EQ(thread_->stats().compute_jobs_cancelled, 2u);
  EXPECT_EQ(thread_->stats().compute_jobs_done, 1u);
}

TEST_F(ComputeGl, FramesAreDrawnWhileALongJobRuns) {
  auto dataset = small_demo();
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  std::atomic<bool> frame_seen{false};
  std::atomic<int> slices_after_frame{0};
  std::promise<core::Status> done;
  auto f = done.get_future();
  ComputeJob job;
  job.slice = [&](ComputeContext&) -> core::Result<bool> {
    std::this_thread::sleep_for(2ms);
    if (!frame_seen) return false;
    return ++slices_after_frame >= 3;  // finishes only after a frame got through
  };
  job.on_done = [&done](core::Status s) { done.set_value(s); };
  thread_->submit_compute(1, std::move(job));
  const core::Scene scene = make_default_scene(dataset->info(), 1.0, core::StandardView::kTop,
                                               core::Projection::kOrthographic);
  auto image = render_sync(*thread_, tp.value(), scene, 32, 32);
  ASSERT_TRUE(image.ok()) << image.error().message;
  frame_seen = true;
  ASSERT_TRUE(wait_for(f));
  EXPECT_TRUE(f.get().ok());
}

TEST_F(ComputeGl, ThePerKeyBoundRefusesAtOnce) {
  RenderThreadOptions options;
  options.max_compute_jobs_per_key = 2;
  auto log = std::make_shared<CapturedLog>();
  auto thread = start_thread(log, options);
  ASSERT_NE(thread, nullptr);
  std::atomic<bool> release{false};
  std::vector<std::promise<core::Status>> done(3);
  std::vector<std::future<core::Status>> futures;
  for (auto& p : done) futures.push_back(p.get_future());
  for (int i = 0; i < 3; ++i) {
    ComputeJob job;
    job.slice = [&release](ComputeContext&) -> core::Result<bool> {
      std::this_thread::sleep_for(1ms);
      return release.load();
    };
    job.on_done = [&done, i](core::Status s) { done[static_cast<std::size_t>(i)].set_value(s); };
    thread->submit_compute(9, std::move(job));
  }
  // The third was refused synchronously, before any of them finished.
  ASSERT_EQ(futures[2].wait_for(0s), std::future_status::ready);
  auto refused = futures[2].get();
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, core::ErrorCode::kResourceExhausted);
  release = true;
  ASSERT_TRUE(wait_for(futures[0]));
  ASSERT_TRUE(wait_for(futures[1]));
  EXPECT_TRUE(futures[0].get().ok());
  EXPECT_TRUE(futures[1].get().ok());
}

}  // namespace
}  // namespace fluocast::render

namespace fluocast::render {
namespace {

// A selection mask texture owned by its key (like segment/'s live selection).
class MaskResource final : public GpuResource {
 public:
  gpu::Texture texture = gpu::Texture::create(GL_TEXTURE_3D);
};

// A compute job on `key` that selects channel 0's voxels with x in [x0, x1) (whole y, z) and
// publishes the mask as the channel's overlay. The texture is kept and refilled by later jobs,
// so a refill changes what frames show without changing any frame set-up.
ComputeJob select_columns(glm::ivec3 dims, int x0, int x1, std::promise<core::Status>* done) {
  ComputeJob job;
  job.slice = [dims, x0, x1](ComputeContext& ctx) -> core::Result<bool> {
    auto* mask = static_cast<MaskResource*>(ctx.resource("mask"));
    if (mask == nullptr) {
      auto created = std::make_unique<MaskResource>();
      glTextureStorage3D(created->texture.id(), 1, GL_R8, dims.x, dims.y, dims.z);
      mask = created.get();
      ctx.put_resource("mask", std::move(created));
    }
    std::vector<std::uint8_t> voxels(static_cast<std::size_t>(dims.x) * dims.y * dims.z, 0);
    for (std::size_t i = 0; i < voxels.size(); ++i) {
      const int x = static_cast<int>(i % static_cast<std::size_t>(dims.x));
      voxels[i] = x >= x0 && x < x1 ? 255 : 0;
    }
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTextureSubImage3D(mask->texture.id(), 0, 0, 0, 0, dims.x, dims.y, dims.z, GL_RED, GL_UNSIGNED_BYTE, voxels.data());
    ChannelOverlay overlay = ctx.overlay(0);
    overlay.selection_mask = mask->texture.id();
    ctx.set_overlay(0, overlay);
    return true;
  };
  job.on_done = [done](core::Status status) { done->set_value(status); };
  return job;
}

testing::ImageResult render_with_overlays_of(RenderThread& thread, std::shared_ptr<const core::Timepoint> tp,
                                             const core::Scene& scene, std::uint64_t key, std::uint64_t overlay_key) {
  auto promise = std::make_shared<std::promise<testing::ImageResult>>();
  auto future = promise->get_future();
  RenderJob job;
  job.timepoint = std::move(tp);
  job.scene = scene;
  job.width = 32;
  job.height = 32;
  job.overlay_key = overlay_key;
  job.on_done = [promise](testing::ImageResult r) { promise->set_value(std::move(r)); };
  thread.submit(key, std::move(job));
  if (future.wait_for(std::chrono::seconds(120)) != std::future_status::ready) {
    return core::make_error(core::ErrorCode::kInternal, "render timed out");
  }
  return future.get();
}

std::size_t differing_pixels(const RenderedImage& a, const RenderedImage& b) {
  std::size_t n = 0;
  for (std::size_t p = 0; p * 4 < a.rgba.size() && p * 4 < b.rgba.size(); ++p) {
    int d = 0;
    for (int c = 0; c < 3; ++c) d += std::abs(a.rgba[p * 4 + c] - b.rgba[p * 4 + c]);
    n += d > 24 ? 1 : 0;
  }
  return n;
}

// Stills, movie frames and independent views render under their own keys but show the session's
// overlays (RenderJob::overlay_key), also after a job changed them without changing any frame
// set-up (the borrowing key's remembered frame and cached layers must not be reused then).
TEST_F(ComputeGl, AJobDrawsTheOverlaysOfItsOverlayKeyAndSeesThemChange) {
  auto dataset = small_demo();
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  const auto timepoint = tp.value();
  const glm::ivec3 dims = timepoint->channels[0]->dims();
  core::Scene scene = make_default_scene(dataset->info(), 1.0, core::StandardView::kTop, core::Projection::kOrthographic);
  constexpr std::uint64_t kSession = 1, kStill = 2, kPlain = 3;

  auto plain = render_with_overlays_of(*thread_, timepoint, scene, kStill, 0);
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  std::promise<core::Status> left_done;
  auto left_future = left_done.get_future();
  thread_->submit_compute(kSession, select_columns(dims, 0, dims.x / 2, &left_done));
  ASSERT_TRUE(wait_for(left_future));
  ASSERT_TRUE(left_future.get().ok());

  auto own_left = render_with_overlays_of(*thread_, timepoint, scene, kSession, 0);
  auto still_left = render_with_overlays_of(*thread_, timepoint, scene, kStill, kSession);
  auto unrelated = render_with_overlays_of(*thread_, timepoint, scene, kPlain, 0);
  ASSERT_TRUE(own_left.ok() && still_left.ok() && unrelated.ok());
  EXPECT_GT(differing_pixels(*plain.value(), *own_left.value()), 20u) << "the session's frame shows the tint";
  EXPECT_EQ(still_left.value()->rgba, own_left.value()->rgba) << "the borrowing key draws the session's overlays";
  EXPECT_EQ(unrelated.value()->rgba, plain.value()->rgba) << "a key without overlay_key shows its own (none)";

  // The same mask texture refilled: frame set-ups are unchanged, the picture is not.
  std::promise<core::Status> right_done;
  auto right_future = right_done.get_future();
  thread_->submit_compute(kSession, select_columns(dims, dims.x / 2, dims.x, &right_done));
  ASSERT_TRUE(wait_for(right_future));
  ASSERT_TRUE(right_future.get().ok());
  const auto reused_before = thread_->stats().frames_reused;
  auto still_right = render_with_overlays_of(*thread_, timepoint, scene, kStill, kSession);
  auto own_right = render_with_overlays_of(*thread_, timepoint, scene, kSession, 0);
  ASSERT_TRUE(still_right.ok() && own_right.ok());
  EXPECT_EQ(thread_->stats().frames_reused, reused_before) << "neither key reused its frame of the old mask";
  EXPECT_GT(differing_pixels(*still_left.value(), *still_right.value()), 20u);
  EXPECT_EQ(still_right.value()->rgba, own_right.value()->rgba);
  // Unchanged overlays: the borrowing key's repeated job is answered from its remembered frame.
  auto again = render_with_overlays_of(*thread_, timepoint, scene, kStill, kSession);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(thread_->stats().frames_reused, reused_before + 1);
  EXPECT_EQ(again.value()->rgba, own_right.value()->rgba);
}

}  // namespace
}  // namespace fluocast::render
