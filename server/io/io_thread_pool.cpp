#include "io/io_thread_pool.hpp"

#include <algorithm>

namespace fluocast::io {

IoThreadPool::IoThreadPool(int threads, std::size_t max_queued) : max_queued_(std::max<std::size_t>(max_queued, 1)) {
  for (int i = 0; i < std::max(threads, 1); ++i) threads_.emplace_back([this] { run(); });
}

IoThreadPool::~IoThreadPool() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    queue_.clear();
  }
  wake_.notify_all();
  for (auto& t : threads_) t.join();
}

bool IoThreadPool::try_post(std::function<void()> task) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ || queue_.size() >= max_queued_) return false;
    queue_.push_back(std::move(task));
  }
  wake_.notify_one();
  return true;
}

std::size_t IoThreadPool::queued() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

void IoThreadPool::run() {
  while (true) {
    std::function<void()> task;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      task = std::move(queue_.front());
      queue_.pop_front();
    }
    task();  // tasks report failures through their own results; nothing here throws by design
  }
}

}  // namespace fluocast::io
