#include "render/cell_worker.hpp"

#include <algorithm>
#include <utility>

#include "render/volume_texture_cache.hpp"

namespace fluocast::render {

CellWorker::CellWorker(std::size_t max_jobs, CellWorkerHooks hooks)
    : max_jobs_(std::max<std::size_t>(1, max_jobs)), hooks_(std::move(hooks)),
      thread_([this](std::stop_token stop) { work(stop); }) {}

CellWorker::~CellWorker() {
  thread_.request_stop();
  if (thread_.joinable()) thread_.join();
}

bool CellWorker::submit(CellJob job) {
  {
    std::lock_guard lock(mutex_);
    if (in_flight_ >= max_jobs_) return false;
    ++in_flight_;
    queue_.push_back(std::move(job));
  }
  job_ready_.notify_one();
  return true;
}

void CellWorker::collect(std::vector<CellResult>& out) {
  std::lock_guard lock(mutex_);
  for (auto& result : done_) out.push_back(std::move(result));
  in_flight_ -= done_.size();
  done_.clear();
}

std::size_t CellWorker::in_flight() const {
  std::lock_guard lock(mutex_);
  return in_flight_;
}

void CellWorker::work(std::stop_token stop) {
  std::unique_lock lock(mutex_);
  for (;;) {
    if (!job_ready_.wait(lock, stop, [&] { return !queue_.empty(); })) return;
    CellJob job = std::move(queue_.front());
    queue_.pop_front();
    lock.unlock();

    if (hooks_.gate) hooks_.gate(stop);
    CellResult result;
    result.ticket = job.ticket;
    if (auto volume = job.volume.lock(); volume && !stop.stop_requested()) {
      // Held only while computing; once this is the last reference nobody will draw the volume.
      const auto cancelled = [&] { return stop.stop_requested() || volume.use_count() == 1; };
      result.min_max = brick_min_max(*volume, job.cell_size, result.dims, cancelled);
    }

    lock.lock();
    if (stop.stop_requested()) return;
    done_.push_back(std::move(result));
    if (hooks_.posted) {
      lock.unlock();
      hooks_.posted();
      lock.lock();
    }
  }
}

}  // namespace fluocast::render
