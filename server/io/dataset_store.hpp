#pragma once
// Datasets shared by all sessions: one StoredDataset per canonical path while anyone holds it.
// Timepoints are read lazily on first request, kept in one host-memory LRU under a byte budget
// (--cache-mb), and prefetched ahead of playback on the I/O pool. Concurrent requests for the
// same timepoint share one read. Everything here is thread-safe; nothing blocks except
// timepoint(), which callers use off the render thread (the render thread uses cached()).
#include <cstddef>
#include <cstdint>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "io/open_dataset.hpp"

namespace fluocast::io {

class BufferPool;
class ReadProgress;
class IoThreadPool;
class TimepointCache;

struct StoreOptions {
  std::size_t cache_bytes = std::size_t{2} << 30;
  int io_threads = 2;
  std::size_t max_queued_reads = 64;  // bounded: extra prefetch requests are dropped
  OpenOptions open;
  // Issue #9 p3: timepoints larger than cache_bytes are streamed from disk box by box
  // (OpenOptions::stream_above_bytes, where the format allows) instead of read whole.
  bool stream_large_timepoints = true;
  // Idle voxel buffers kept for reuse by later reads (0 disables recycling).
  std::size_t recycle_bytes = std::size_t{256} << 20;
};

class StoredDataset {
 public:
  const core::DatasetInfo& info() const { return dataset_->info(); }
  const std::string& canonical_path() const { return path_; }
  // The underlying dataset (its info; reads through it bypass the cache, so use timepoint()).
  const std::shared_ptr<core::Dataset>& dataset() const { return dataset_; }

  // The timepoint from the cache, from a read already in flight, or read now. Blocks.
  core::Result<std::shared_ptr<const core::Timepoint>> timepoint(int t);
  // The cached timepoint, or null; never blocks on I/O (for the render thread).
  std::shared_ptr<const core::Timepoint> cached(int t) const;
  // Schedules reads of the `count` timepoints after `from` (wrapping when `loop`) that are
  // neither cached nor in flight. Returns how many were queued.
  int prefetch(int from, int count, bool loop);

  StoredDataset(std::uint64_t id, std::string path, std::shared_ptr<core::Dataset> dataset,
                std::shared_ptr<TimepointCache> cache, std::weak_ptr<IoThreadPool> pool);
  ~StoredDataset();

 private:
  using TimepointResult = core::Result<std::shared_ptr<const core::Timepoint>>;
  using Shared = std::shared_future<TimepointResult>;
  using Promise = std::shared_ptr<std::promise<TimepointResult>>;
  // The in-flight read of t, and a promise when the caller is the one who must perform it.
  std::pair<Shared, Promise> claim(int t);
  void perform(int t, const Promise& promise);
  void abandon(int t, const Promise& promise);

  const std::uint64_t id_;
  const std::string path_;
  std::shared_ptr<core::Dataset> dataset_;
  std::shared_ptr<TimepointCache> cache_;
  std::weak_ptr<IoThreadPool> pool_;
  mutable std::mutex mutex_;
  std::map<int, Shared> in_flight_;
  std::weak_ptr<StoredDataset> self_;
  friend class DatasetStore;
};

class DatasetStore {
 public:
  explicit DatasetStore(StoreOptions options = {});
  ~DatasetStore();
  DatasetStore(const DatasetStore&) = delete;
  DatasetStore& operator=(const DatasetStore&) = delete;

  // Opens (or returns the already open) dataset at `path`; files and folders alike. `progress`
  // (optional) counts and may cancel this caller's read; a caller that joins another's open of
  // the same path waits for it (and opens again itself if that one was cancelled).
  core::Result<std::shared_ptr<StoredDataset>> open(const std::string& path, ReadProgress* progress = nullptr);

  struct Stats {
    std::size_t cached_bytes = 0, cached_timepoints = 0, budget_bytes = 0, open_datasets = 0;
    std::uint64_t hits = 0, misses = 0, evictions = 0;
    std::size_t recycled_buffers = 0;
  };
  Stats stats() const;

 private:
  StoreOptions options_;
  std::shared_ptr<TimepointCache> cache_;
  std::shared_ptr<BufferPool> buffers_;
  using OpenResult = core::Result<std::shared_ptr<StoredDataset>>;
  mutable std::mutex mutex_;
  std::map<std::string, std::weak_ptr<StoredDataset>> open_;
  // Opens in progress: a second request for the same path waits for the first; other paths
  // open concurrently.
  std::map<std::string, std::shared_future<OpenResult>> opening_;
  std::uint64_t next_id_ = 1;
  std::shared_ptr<IoThreadPool> pool_;  // last: destroyed (joined) first
};

}  // namespace fluocast::io
