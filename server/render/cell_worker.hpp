#pragma once
// Computes the occupancy cells of in-memory channel volumes (brick_min_max: one pass over every
// voxel, seconds at 2 GiB) on one worker thread, so that the render thread only draws
// (BrickOccupancy asks, and collects the results at begin_frame). Bounded: at most `max_jobs`
// jobs are queued, running or waiting to be collected. A job holds its volume weakly until the
// worker reaches it and stops early once the worker holds the last reference (the volume went
// away) or at shutdown. Thread-safe; no GL.
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <stop_token>
#include <thread>
#include <vector>

#include <glm/vec3.hpp>

#include "core/volume.hpp"

namespace fluocast::render {

struct CellJob {
  std::uint64_t ticket = 0;  // the caller's handle (unique per job)
  std::weak_ptr<const core::Volume> volume;
  int cell_size = 0;
};

struct CellResult {
  std::uint64_t ticket = 0;
  std::vector<float> min_max;  // brick_min_max's; empty when dropped or cancelled
  glm::ivec3 dims{0};
};

struct CellWorkerHooks {
  // Tests: before each computation, on the worker (may block until `stop` is requested), and
  // after its result is posted.
  std::function<void(std::stop_token stop)> gate;
  std::function<void()> posted;
};

class CellWorker {
 public:
  CellWorker(std::size_t max_jobs, CellWorkerHooks hooks = {});
  ~CellWorker();  // drops what is queued, stops the computation in progress at its next slice, joins
  CellWorker(const CellWorker&) = delete;
  CellWorker& operator=(const CellWorker&) = delete;

  // False when `max_jobs` jobs are already queued, running or uncollected (ask again later).
  bool submit(CellJob job);
  // Appends the finished results to `out` without blocking.
  void collect(std::vector<CellResult>& out);
  std::size_t in_flight() const;  // submitted and not yet collected

 private:
  void work(std::stop_token stop);

  const std::size_t max_jobs_;
  const CellWorkerHooks hooks_;
  mutable std::mutex mutex_;
  std::condition_variable_any job_ready_;
  std::deque<CellJob> queue_;
  std::vector<CellResult> done_;
  std::size_t in_flight_ = 0;
  std::jthread thread_;  // last: started after the state above, stopped and joined first
};

}  // namespace fluocast::render
