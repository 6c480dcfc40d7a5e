#include "io/dataset_store.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <system_error>

#include "io/buffer_pool.hpp"
#include "io/io_thread_pool.hpp"
#include "io/read_progress.hpp"
#include "io/timepoint_cache.hpp"

namespace fluocast::io {

namespace fs = std::filesystem;

StoredDataset::StoredDataset(std::uint64_t id, std::string path, std::shared_ptr<core::Dataset> dataset,
                             std::shared_ptr<TimepointCache> cache, std::weak_ptr<IoThreadPool> pool)
    : id_(id), path_(std::move(path)), dataset_(std::move(dataset)), cache_(std::move(cache)), pool_(std::move(pool)) {}

StoredDataset::~StoredDataset() { cache_->erase_dataset(id_); }

std::shared_ptr<const core::Timepoint> StoredDataset::cached(int t) const { return cache_->find({id_, t}); }

std::pair<StoredDataset::Shared, StoredDataset::Promise> StoredDataset::claim(int t) {
  std::lock_guard lock(mutex_);
  if (auto it = in_flight_.find(t); it != in_flight_.end()) return {it->second, nullptr};
  auto promise = std::make_shared<std::promise<TimepointResult>>();
  Shared future = promise->get_future().share();
  in_flight_.emplace(t, future);
  return {future, promise};
}

void StoredDataset::perform(int t, const Promise& promise) {
  TimepointResult result = dataset_->timepoint(t);
  if (result) cache_->insert({id_, t}, result.value());
  {
    std::lock_guard lock(mutex_);
    in_flight_.erase(t);
  }
  promise->set_value(std::move(result));
}

void StoredDataset::abandon(int t, const Promise& promise) {
  {
    std::lock_guard lock(mutex_);
    in_flight_.erase(t);
  }
  promise->set_value(core::make_error(core::ErrorCode::kCancelled, "prefetch dropped"));
}

core::Result<std::shared_ptr<const core::Timepoint>> StoredDataset::timepoint(int t) {
  const int count = info().timepoint_count;
  if (t < 0 || t >= count) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            "timepoint " + std::to_string(t) + " is outside 0.." + std::to_string(count - 1));
  }
  // A dropped prefetch that a waiter joined reports kCancelled: read again (at most a few times).
  for (int attempt = 0; attempt < 4; ++attempt) {
    if (auto hit = cache_->find({id_, t})) return hit;
    auto [future, promise] = claim(t);
    if (promise) perform(t, promise);
    TimepointResult result = core::make_error(core::ErrorCode::kCancelled, "read abandoned");
    try {
      result = future.get();
    } catch (const std::future_error&) {
      // The store shut down with the read still queued: treated like a dropped prefetch.
    }
    if (result || result.error().code != core::ErrorCode::kCancelled) return result;
  }
  return core::make_error(core::ErrorCode::kResourceExhausted, "the I/O queue is saturated");
}

int StoredDataset::prefetch(int from, int count, bool loop) {
  auto pool = pool_.lock();
  auto self = self_.lock();
  if (!pool || !self) return 0;
  const int total = info().timepoint_count;
  int queued = 0;
  for (int i = 1; i <= count && i < total; ++i) {
    int t = from + i;
    if (t >= total) {
      if (!loop) break;
      t %= total;
    }
    if (t < 0 || cache_->contains({id_, t})) continue;
    Promise promise = claim(t).second;  // a named variable: lambdas cannot capture bindings in clang 14
    if (!promise) continue;  // already in flight
    if (!pool->try_post([self, t, promise] { self->perform(t, promise); })) {
      abandon(t, promise);
      break;  // the queue is full: later ones would be dropped too
    }
    ++queued;
  }
  return queued;
}

DatasetStore::DatasetStore(StoreOptions options)
    : options_(std::move(options)),
      cache_(std::make_shared<TimepointCache>(options_.cache_bytes)),
      buffers_(options_.recycle_bytes > 0 ? std::make_shared<BufferPool>(options_.recycle_bytes) : nullptr),
      pool_(std::make_shared<IoThreadPool>(options_.io_threads, options_.max_queued_reads)) {}

DatasetStore::~DatasetStore() = default;

core::Result<std::shared_ptr<StoredDataset>> DatasetStore::open(const std::string& path, ReadProgress* progress) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(fs::path(path), ec);
  const std::string key = ec ? path : canonical.string();
  std::promise<OpenResult> promise;
  for (;;) {
    std::unique_lock lock(mutex_);
    if (auto it = open_.find(key); it != open_.end()) {
      if (auto existing = it->second.lock()) return existing;
    }
    if (auto it = opening_.find(key); it != opening_.end()) {
      auto pending = it->second;  // a copy: the entry is erased when that open finishes
      lock.unlock();
      // Our own cancel still ends the wait promptly.
      while (pending.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready) {
        if (auto s = check_cancelled(progress); !s) return s.error();
      }
      OpenResult joined = pending.get();
      // Someone else's cancel is not ours: open it ourselves (unless we were cancelled too).
      if (joined || joined.error().code != core::ErrorCode::kCancelled) return joined;
      if (auto s = check_cancelled(progress); !s) return s.error();
      continue;
    }
    opening_.emplace(key, promise.get_future().share());
    break;
  }
  // Read outside the lock: opening reads metadata and one timepoint.
  OpenResult result = [&]() -> OpenResult {
    OpenOptions open_options = options_.open;
    open_options.buffers = buffers_;
    if (options_.stream_large_timepoints && open_options.stream_above_bytes == 0) {
      open_options.stream_above_bytes = std::max<std::size_t>(options_.cache_bytes, 1);
    }
    auto dataset = open_dataset(key, open_options, progress);
    if (!dataset) return dataset.error();
    std::uint64_t id = 0;
    {
      std::lock_guard lock(mutex_);
      id = next_id_++;
    }
    auto stored = std::make_shared<StoredDataset>(id, key, std::move(dataset).value(), cache_, pool_);
    stored->self_ = stored;
    // Timepoint 0 was read while opening: cache it so the first frame needs no second read.
    if (auto first = stored->dataset_->timepoint(0)) cache_->insert({stored->id_, 0}, first.value());
    return stored;
  }();
  {
    std::lock_guard lock(mutex_);
    if (result) {
      std::erase_if(open_, [](const auto& entry) { return entry.second.expired(); });
      open_[key] = result.value();
    }
    opening_.erase(key);
  }
  promise.set_value(result);
  return result;
}

DatasetStore::Stats DatasetStore::stats() const {
  const TimepointCache::Stats c = cache_->stats();
  Stats s;
  s.cached_bytes = c.bytes;
  s.cached_timepoints = c.entries;
  s.budget_bytes = c.budget;
  s.hits = c.hits;
  s.misses = c.misses;
  s.evictions = c.evictions;
  s.recycled_buffers = buffers_ ? buffers_->reused() : 0;
  std::lock_guard lock(mutex_);
  for (const auto& [key, weak] : open_) s.open_datasets += weak.expired() ? 0 : 1;
  return s;
}

}  // namespace fluocast::io
