#include "io/timepoint_cache.hpp"

namespace fluocast::io {

std::size_t TimepointCache::size_of(const core::Timepoint& tp) {
  std::size_t bytes = 0;
  for (const auto& channel : tp.channels) bytes += channel ? channel->byte_size() : 0;
  for (const auto& level : tp.levels) {
    for (const auto& channel : level) bytes += channel ? channel->byte_size() : 0;
  }
  return bytes;
}

std::shared_ptr<const core::Timepoint> TimepointCache::find(Key key) {
  std::lock_guard lock(mutex_);
  auto it = entries_.find(key);
  if (it == entries_.end()) {
    ++misses_;
    return nullptr;
  }
  ++hits_;
  lru_.splice(lru_.begin(), lru_, it->second.recency);
  return it->second.timepoint;
}

bool TimepointCache::contains(Key key) const {
  std::lock_guard lock(mutex_);
  return entries_.count(key) != 0;
}

void TimepointCache::insert(Key key, std::shared_ptr<const core::Timepoint> timepoint) {
  if (!timepoint) return;
  const std::size_t bytes = size_of(*timepoint);
  std::lock_guard lock(mutex_);
  if (auto it = entries_.find(key); it != entries_.end()) {
    bytes_ -= it->second.bytes;
    lru_.erase(it->second.recency);
    entries_.erase(it);
  }
  if (bytes > budget_) return;
  while (bytes_ + bytes > budget_ && !lru_.empty()) {
    const Key victim = lru_.back();
    lru_.pop_back();
    auto v = entries_.find(victim);
    bytes_ -= v->second.bytes;
    entries_.erase(v);
    ++evictions_;
  }
  lru_.push_front(key);
  entries_.emplace(key, Entry{std::move(timepoint), bytes, lru_.begin()});
  bytes_ += bytes;
}

void TimepointCache::erase_dataset(std::uint64_t dataset) {
  std::lock_guard lock(mutex_);
  for (auto it = entries_.lower_bound({dataset, std::numeric_limits<int>::min()});
       it != entries_.end() && it->first.first == dataset;) {
    bytes_ -= it->second.bytes;
    lru_.erase(it->second.recency);
    it = entries_.erase(it);
  }
}

TimepointCache::Stats TimepointCache::stats() const {
  std::lock_guard lock(mutex_);
  return {bytes_, entries_.size(), budget_, hits_, misses_, evictions_};
}

}  // namespace fluocast::io
