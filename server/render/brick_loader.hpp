#pragma once
// Reads streamed channels' bricks (core::Volume::is_streamed) off the render thread: a small pool
// of worker threads takes requests from a bounded queue, nearest first (the render thread queues
// them in visibility order), reads each box through the volume's VoxelSource, maps float NaN/Inf
// like the whole-volume upload and measures the brick's value range (and, asked, its exact
// occupancy cells); the finished bricks wait for the render thread to collect them. The loader
// owns no budget: BrickCache reserves a request's bytes before submitting it and accounts them
// until the brick is filed or dropped.
// Queued requests can be cancelled (a newer frame's list replaces them); a request whose volume
// is gone when a worker reaches it is dropped unread. Thread-safe; no GL.
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "render/streamed_brick_ranges.hpp"

namespace fluocast::render {

struct BrickLoadRequest {
  std::uint64_t ticket = 0;  // the caller's handle (unique per request)
  std::weak_ptr<const core::Volume> volume;
  glm::ivec3 origin{0};
  glm::ivec3 size{0};
  std::size_t bytes = 0;  // size.x*size.y*size.z*bytes per voxel, reserved by the caller
  // > 0: also the brick's exact occupancy cells of this edge (streamed_brick_ranges.hpp
  // BrickCells, `cell_bytes` of them, reserved too), computed here rather than on the render thread.
  int cell_size = 0;
  std::size_t cell_bytes = 0;
};

struct BrickLoadResult {
  std::uint64_t ticket = 0;
  std::size_t bytes = 0;
  bool dropped = false;  // the volume was gone: nothing read
  core::Status status;   // a failed read (the message names what failed, never a path)
  std::shared_ptr<const std::vector<std::byte>> data;
  float range[2] = {0.0f, 0.0f};  // brick_value_ranges' units
  std::shared_ptr<const BrickCells> cells;  // with a cell_size: the brick's exact cells
};

class BrickLoader {
 public:
  // `threads` workers (at least 1); at most `max_queued` requests wait at once.
  BrickLoader(int threads, std::size_t max_queued);
  ~BrickLoader();  // cancels what is queued, finishes the reads in progress, joins
  BrickLoader(const BrickLoader&) = delete;
  BrickLoader& operator=(const BrickLoader&) = delete;

  // Queues a request at the back (after the nearer ones) or, `urgent`, at the front (the render
  // thread waits for it now). False when the queue is full (a non-urgent request is a hint); an
  // urgent request always fits: it displaces the last queued one, which goes to `displaced`.
  bool submit(BrickLoadRequest request, bool urgent = false, std::vector<BrickLoadRequest>* displaced = nullptr);
  // Moves every queued (not started) request into `out`; reads already running go on.
  void cancel_queued(std::vector<BrickLoadRequest>& out);
  // Appends the finished results to `out` without blocking.
  void collect(std::vector<BrickLoadResult>& out);
  // Blocks until at least one result is finished, then appends them; returns at once when nothing
  // is queued, running or finished.
  void wait(std::vector<BrickLoadResult>& out);

  std::size_t queued() const;
  std::size_t max_queued() const { return max_queued_; }
  int threads() const { return static_cast<int>(workers_.size()); }

 private:
  void work();

  const std::size_t max_queued_;
  mutable std::mutex mutex_;
  std::condition_variable work_ready_;  // workers: a request or stop
  std::condition_variable done_ready_;  // the render thread: a result
  std::deque<BrickLoadRequest> queue_;
  std::vector<BrickLoadResult> done_;
  std::size_t running_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace fluocast::render
