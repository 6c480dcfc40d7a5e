#pragma once
// Shared helpers of the render GL tests: a render thread with a KHR_debug context whose log lines
// are captured, synchronous rendering, small demo scenes, image statistics.
#include <chrono>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/demo_dataset.hpp"
#include "render/default_scene.hpp"
#include "render/render_thread.hpp"

namespace fluocast::render::testing {

struct CapturedLog {
  std::mutex mutex;
  std::vector<std::string> lines;
  bool contains(const std::string& needle) {
    std::lock_guard lock(mutex);
    for (const auto& l : lines) {
      if (l.find(needle) != std::string::npos) return true;
    }
    return false;
  }
};

inline std::unique_ptr<RenderThread> start_thread(const std::shared_ptr<CapturedLog>& log, RenderThreadOptions options = {}) {
  options.debug_context = true;
  options.log = [log](std::string_view line) {
    std::lock_guard lock(log->mutex);
    log->lines.emplace_back(line);
  };
  auto thread = RenderThread::start(options);
  if (!thread) {
    ADD_FAILURE() << "render thread did not start: " << thread.error().message;
    return nullptr;
  }
  return std::move(thread.value());
}

// A thread that skips wherever a cell is empty (the GPU rule) and counts the skipped samples, and
// one that never skips: the reference image. Both start from `base` (bricking, budgets).
struct SkippingAndPlain {
  std::shared_ptr<CapturedLog> log = std::make_shared<CapturedLog>();
  std::unique_ptr<RenderThread> skipping;
  std::unique_ptr<RenderThread> plain;
  explicit SkippingAndPlain(RenderThreadOptions base = {}) {
    RenderThreadOptions counting = base;
    counting.count_skipped_samples = true;
    skipping = start_thread(log, counting);
    RenderThreadOptions off = base;
    off.skip_empty_space = false;
    plain = start_thread(log, off);
  }
};

// A scene change between two skipping frames, and whether it rebuilds the pass's occupancy grid
// (a threshold) or keeps it (the camera, a colour).
struct OccupancyStep {
  const char* name;
  std::function<void(core::Scene&)> change;
  bool rebuilds;
};

using ImageResult = core::Result<std::shared_ptr<const RenderedImage>>;

inline ImageResult render_sync(RenderThread& thread, std::shared_ptr<const core::Timepoint> tp, const core::Scene& scene,
                               int width, int height, std::uint64_t key = 1) {
  auto promise = std::make_shared<std::promise<ImageResult>>();
  auto future = promise->get_future();
  RenderJob job;
  job.timepoint = std::move(tp);
  job.scene = scene;
  job.width = width;
  job.height = height;
  job.on_done = [promise](ImageResult r) { promise->set_value(std::move(r)); };
  thread.submit(key, std::move(job));
  if (future.wait_for(std::chrono::seconds(120)) != std::future_status::ready) {
    return core::make_error(core::ErrorCode::kInternal, "render timed out");
  }
  return future.get();
}

// The demo at test size: 48 x 48 x 16 voxels of 0.4 x 0.4 x 1.2 µm (a 19.2 µm cube).
inline std::shared_ptr<core::Dataset> small_demo() {
  core::DemoOptions options;
  options.dims = {48, 48, 16};
  return core::make_demo_dataset(options);
}

inline double luminance(const std::vector<std::uint8_t>& rgba, std::size_t pixel) {
  return 0.2126 * rgba[pixel * 4] + 0.7152 * rgba[pixel * 4 + 1] + 0.0722 * rgba[pixel * 4 + 2];
}

}  // namespace fluocast::render::testing
