#pragma once
// Host-memory LRU of decoded timepoints, shared by every dataset of a DatasetStore, under one
// byte budget. Entries are shared_ptrs: evicting drops the cache's reference only, so a
// timepoint a session still shows stays valid (and is counted again once re-inserted).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <utility>

#include "core/dataset.hpp"

namespace fluocast::io {

class TimepointCache {
 public:
  explicit TimepointCache(std::size_t budget_bytes) : budget_(budget_bytes) {}

  using Key = std::pair<std::uint64_t, int>;  // (dataset id, timepoint)
  std::shared_ptr<const core::Timepoint> find(Key key);  // counts a hit or miss, refreshes recency
  bool contains(Key key) const;
  // Inserts (or refreshes) and evicts least recently used entries to stay within the budget.
  // A timepoint larger than the whole budget is not kept.
  void insert(Key key, std::shared_ptr<const core::Timepoint> timepoint);
  void erase_dataset(std::uint64_t dataset);

  struct Stats {
    std::size_t bytes = 0, entries = 0, budget = 0;
    std::uint64_t hits = 0, misses = 0, evictions = 0;
  };
  Stats stats() const;

  static std::size_t size_of(const core::Timepoint& tp);

 private:
  struct Entry {
    std::shared_ptr<const core::Timepoint> timepoint;
    std::size_t bytes = 0;
    std::list<Key>::iterator recency;
  };
  const std::size_t budget_;
  mutable std::mutex mutex_;
  std::list<Key> lru_;  // front = most recent
  std::map<Key, Entry> entries_;
  std::size_t bytes_ = 0;
  std::uint64_t hits_ = 0, misses_ = 0, evictions_ = 0;
};

}  // namespace fluocast::io
