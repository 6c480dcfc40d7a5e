#pragma once
// A RenderThread test double for session/net unit tests (the real one needs EGL; integration
// tests use it). Honours the contract: latest-wins per key, forget(), on_done off the caller's
// thread in immediate mode. Images are synthetic: a pattern derived from the camera orientation
// and the channel colors, so a camera turn changes the picture and a pure target shift does not.
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "render/render_thread.hpp"

namespace fluocast::test {

class FakeRenderThread : public render::RenderThread {
 public:
  enum class Mode {
    kManual,     // jobs wait until complete_pending() runs them on the test's thread
    kImmediate,  // a worker thread renders each job as soon as it arrives
  };

  explicit FakeRenderThread(Mode mode, double render_ms = 1.0) : mode_(mode), render_ms_(render_ms) {
    info_ = {"surfaceless", "fake vendor", "fake renderer", "4.5 fake"};
    if (mode_ == Mode::kImmediate) worker_ = std::thread([this] { run(); });
  }
  ~FakeRenderThread() override {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_all();
    if (worker_.joinable()) worker_.join();
  }

  const render::GpuInfo& gpu_info() const override { return info_; }

  void submit(std::uint64_t key, render::RenderJob job) override {
    {
      std::lock_guard lock(mutex_);
      ++submitted_;
      if (pending_.count(key) != 0) ++replaced_;
      pending_[key] = std::move(job);
    }
    wake_.notify_all();
  }

  void forget(std::uint64_t key) override {
    std::lock_guard lock(mutex_);
    pending_.erase(key);
  }

  // No GL here: compute jobs are refused at once (tests of compute use the real thread).
  void submit_compute(std::uint64_t /*key*/, render::ComputeJob job) override {
    {
      std::lock_guard lock(mutex_);
      ++compute_refused_;
    }
    if (job.on_done) job.on_done(core::make_error(core::ErrorCode::kUnsupported, "the fake renderer runs no compute jobs"));
  }
  void cancel_compute(std::uint64_t /*key*/) override {}
  void cancel_compute_job(std::uint64_t /*key*/, std::uint64_t /*job_id*/) override {}
  std::uint64_t compute_refused() const {
    std::lock_guard lock(mutex_);
    return compute_refused_;
  }

  render::RenderStats stats() const override {
    std::lock_guard lock(mutex_);
    render::RenderStats s;
    s.frames = frames_;
    s.replaced = replaced_;
    return s;
  }

  // Manual mode: renders every pending job now (on the caller's thread); returns how many.
  int complete_pending() {
    std::map<std::uint64_t, render::RenderJob> jobs;
    {
      std::lock_guard lock(mutex_);
      jobs.swap(pending_);
    }
    for (auto& [key, job] : jobs) finish(job);
    return static_cast<int>(jobs.size());
  }

  std::size_t pending_count() const {
    std::lock_guard lock(mutex_);
    return pending_.size();
  }
  std::uint64_t submitted() const {
    std::lock_guard lock(mutex_);
    return submitted_;
  }
  // The scene and size of the newest pending job (manual mode).
  std::optional<render::RenderJob> peek_pending() const {
    std::lock_guard lock(mutex_);
    if (pending_.empty()) return std::nullopt;
    render::RenderJob copy;
    copy.scene = pending_.begin()->second.scene;
    copy.width = pending_.begin()->second.width;
    copy.height = pending_.begin()->second.height;
    return copy;
  }

  // The pending jobs' keys, ascending (manual mode).
  std::vector<std::uint64_t> pending_keys() const {
    std::lock_guard lock(mutex_);
    std::vector<std::uint64_t> keys;
    for (const auto& [key, job] : pending_) keys.push_back(key);
    return keys;
  }
  // The scene and size of the pending job of `key` (manual mode).
  std::optional<render::RenderJob> peek_pending(std::uint64_t key) const {
    std::lock_guard lock(mutex_);
    auto it = pending_.find(key);
    if (it == pending_.end()) return std::nullopt;
    render::RenderJob copy;
    copy.scene = it->second.scene;
    copy.width = it->second.width;
    copy.height = it->second.height;
    return copy;
  }

  // The timepoint and the scene of the newest job rendered (null before any).
  std::pair<std::shared_ptr<const core::Timepoint>, core::Scene> last_rendered() const {
    std::lock_guard lock(mutex_);
    return {last_timepoint_, last_scene_};
  }

  static std::vector<std::uint8_t> synthetic_pixels(const render::RenderJob& job) {
    std::vector<std::uint8_t> px(static_cast<std::size_t>(job.width) * job.height * 4);
    const auto& q = job.scene.view.camera.orientation;
    const double phase = 7.0 * q.x + 5.0 * q.y + 3.0 * q.z;
    glm::vec3 tint{0.5f};
    if (!job.scene.channels.empty()) tint = job.scene.channels[0].color;
    for (int y = 0; y < job.height; ++y) {
      for (int x = 0; x < job.width; ++x) {
        auto* p = &px[(static_cast<std::size_t>(y) * job.width + x) * 4];
        const double u = static_cast<double>(x) / job.width;
        const double v = static_cast<double>(y) / job.height;
        const double wave = 0.5 + 0.5 * std::sin(6.0 * (u + phase) + 4.0 * v);
        p[0] = static_cast<std::uint8_t>(255.0 * wave * tint.r);
        p[1] = static_cast<std::uint8_t>(255.0 * (1.0 - wave) * tint.g);
        p[2] = static_cast<std::uint8_t>(255.0 * v * tint.b);
        p[3] = 255;
      }
    }
    return px;
  }

 private:
  void finish(render::RenderJob& job) {
    auto image = std::make_shared<render::RenderedImage>();
    image->width = job.width;
    image->height = job.height;
    image->bottom_up = true;
    image->rgba = synthetic_pixels(job);
    image->render_ms = render_ms_;
    image->scene_revision = job.scene.revision;
    {
      std::lock_guard lock(mutex_);
      ++frames_;
      last_timepoint_ = job.timepoint;
      last_scene_ = job.scene;
    }
    job.on_done(std::shared_ptr<const render::RenderedImage>(std::move(image)));
  }

  void run() {
    std::unique_lock lock(mutex_);
    while (true) {
      wake_.wait(lock, [&] { return stopping_ || !pending_.empty(); });
      if (stopping_) return;
      auto node = pending_.extract(pending_.begin());
      lock.unlock();
      if (render_ms_ > 0) std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(render_ms_));
      finish(node.mapped());
      lock.lock();
    }
  }

  const Mode mode_;
  const double render_ms_;
  render::GpuInfo info_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::uint64_t, render::RenderJob> pending_;
  std::uint64_t submitted_ = 0;
  std::uint64_t replaced_ = 0;
  std::uint64_t frames_ = 0;
  std::shared_ptr<const core::Timepoint> last_timepoint_;
  core::Scene last_scene_;
  std::uint64_t compute_refused_ = 0;
  bool stopping_ = false;
  std::thread worker_;
};

}  // namespace fluocast::test
