#pragma once
// The render thread's inbox: at most one pending job per key (a newer job replaces the older one,
// latest wins) and keys served round-robin in key order, so one busy session cannot starve
// another. Bounded by the number of keys. Thread-safe; plain data, no GL.
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <utility>

namespace fluocast::render {

template <typename Job>
class JobQueue {
 public:
  explicit JobQueue(std::size_t max_keys) : max_keys_(max_keys) {}

  enum class Push { kQueued, kReplaced, kFull, kClosed };

  // Queues `job` for `key`. kReplaced: an older pending job of `key` was dropped. kFull/kClosed:
  // `job` was not queued (too many distinct keys pending, or the queue is closed) and is left
  // in `job` so the caller can report the failure.
  Push push(std::uint64_t key, Job& job) {
    Push result = Push::kQueued;
    {
      std::lock_guard lock(mutex_);
      if (closed_) return Push::kClosed;
      auto it = pending_.find(key);
      if (it != pending_.end()) {
        it->second = std::move(job);
        result = Push::kReplaced;
        ++replaced_;
      } else {
        if (pending_.size() >= max_keys_) return Push::kFull;
        pending_.emplace(key, std::move(job));
      }
    }
    ready_.notify_one();
    return result;
  }

  // Drops the pending job of `key` (true when there was one).
  bool forget(std::uint64_t key) {
    std::lock_guard lock(mutex_);
    return pending_.erase(key) > 0;
  }

  // The next job in round-robin order: the first key after the last one served, wrapping.
  // Waits while nothing is pending when `wait` is true; returns nullopt when closed (or when
  // nothing is pending and wait is false).
  std::optional<std::pair<std::uint64_t, Job>> pop(bool wait) {
    std::unique_lock lock(mutex_);
    if (wait) ready_.wait(lock, [&] { return closed_ || woken_ || !pending_.empty(); });
    woken_ = false;
    if (closed_ || pending_.empty()) return std::nullopt;
    auto it = has_last_ ? pending_.upper_bound(last_key_) : pending_.begin();
    if (it == pending_.end()) it = pending_.begin();
    std::pair<std::uint64_t, Job> out(it->first, std::move(it->second));
    pending_.erase(it);
    last_key_ = out.first;
    has_last_ = true;
    return out;
  }

  // Makes a waiting (or the next) pop return even when nothing is pending: other work arrived.
  void wake() {
    {
      std::lock_guard lock(mutex_);
      woken_ = true;
    }
    ready_.notify_all();
  }

  // Wakes every waiter; later pushes are refused and pending jobs are dropped.
  void close() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
      pending_.clear();
    }
    ready_.notify_all();
  }

  bool closed() const {
    std::lock_guard lock(mutex_);
    return closed_;
  }
  std::size_t size() const {
    std::lock_guard lock(mutex_);
    return pending_.size();
  }
  std::uint64_t replaced() const {
    std::lock_guard lock(mutex_);
    return replaced_;
  }

 private:
  const std::size_t max_keys_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::map<std::uint64_t, Job> pending_;
  std::uint64_t last_key_ = 0;
  bool has_last_ = false;
  bool closed_ = false;
  bool woken_ = false;
  std::uint64_t replaced_ = 0;
};

}  // namespace fluocast::render
