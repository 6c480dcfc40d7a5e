#pragma once
// A fixed set of threads for reading and prefetching timepoints, fed by a bounded queue:
// try_post() refuses work when the queue is full (prefetches are hints and may be dropped).
// The destructor drops queued tasks, waits for running ones and joins the threads.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace fluocast::io {

class IoThreadPool {
 public:
  IoThreadPool(int threads, std::size_t max_queued);
  ~IoThreadPool();
  IoThreadPool(const IoThreadPool&) = delete;
  IoThreadPool& operator=(const IoThreadPool&) = delete;

  bool try_post(std::function<void()> task);
  std::size_t queued() const;

 private:
  void run();

  const std::size_t max_queued_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> queue_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace fluocast::io
