// DatasetStore: one copy per canonical path, lazy timepoints, LRU under the budget, prefetch.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "io/dataset_store.hpp"
#include "io/io_thread_pool.hpp"
#include "io/timepoint_cache.hpp"
#include "tiff_writer.hpp"

namespace fluocast::io {
namespace {

using test::TempDir;
using test::TiffSpec;

// A folder of `count` timepoints, each 16x16x4 u16 (2 KiB), value = t.
void write_series(const TempDir& dir, int count) {
  for (int t = 0; t < count; ++t) {
    TiffSpec s;
    s.width = s.height = 16;
    s.pages = 4;
    s.value = [t](int, int, int, int) { return t + 1; };
    test::write_tiff(dir / ("cells_T" + std::to_string(t) + ".tif"), s);
  }
}

constexpr std::size_t kTimepointBytes = 16 * 16 * 4 * 2;

TEST(DatasetStore, OneCopyPerCanonicalPath) {
  TempDir dir;
  write_series(dir, 3);
  DatasetStore store;
  auto a = store.open(dir.path().string());
  ASSERT_TRUE(a.ok()) << a.error().message;
  auto b = store.open((dir.path() / "." / "").string());
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(a.value().get(), b.value().get());
  std::filesystem::create_directory_symlink(dir.path(), dir.path().string() + "_link");
  auto c = store.open(dir.path().string() + "_link");
  std::filesystem::remove(dir.path().string() + "_link");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(a.value().get(), c.value().get());
  EXPECT_EQ(store.stats().open_datasets, 1u);
  EXPECT_FALSE(store.open((dir / "missing").string()).ok());
}

TEST(DatasetStore, ConcurrentOpensOfOnePathYieldOneDataset) {
  TempDir dir;
  write_series(dir, 2);
  DatasetStore store;
  std::vector<std::thread> threads;
  std::vector<std::shared_ptr<StoredDataset>> keep(6);
  for (int i = 0; i < 6; ++i) {
    threads.emplace_back([&, i] {
      auto d = store.open(dir.path().string());
      if (d) keep[static_cast<std::size_t>(i)] = d.value();
    });
  }
  for (auto& t : threads) t.join();
  for (const auto& d : keep) {
    ASSERT_NE(d, nullptr);
    EXPECT_EQ(d.get(), keep[0].get());
  }
  EXPECT_EQ(store.stats().open_datasets, 1u);
}

TEST(DatasetStore, LazyReadsAndLruUnderBudget) {
  TempDir dir;
  write_series(dir, 6);
  StoreOptions options;
  options.cache_bytes = 3 * kTimepointBytes;
  DatasetStore store(options);
  auto d = store.open(dir.path().string());
  ASSERT_TRUE(d.ok()) << d.error().message;
  auto& ds = *d.value();
  EXPECT_EQ(ds.info().timepoint_count, 6);
  EXPECT_NE(ds.cached(0), nullptr);  // read while opening
  EXPECT_EQ(ds.cached(1), nullptr);  // not read yet
  for (int t = 0; t < 6; ++t) {
    auto tp = ds.timepoint(t);
    ASSERT_TRUE(tp.ok()) << tp.error().message;
    EXPECT_EQ(tp.value()->index, t);
    EXPECT_EQ(tp.value()->channels[0]->raw(0, 0, 0), t + 1);
  }
  const auto stats = store.stats();
  EXPECT_LE(stats.cached_bytes, options.cache_bytes);
  EXPECT_EQ(stats.cached_timepoints, 3u);
  EXPECT_GE(stats.evictions, 3u);
  EXPECT_EQ(ds.cached(0), nullptr);  // least recently used went first
  EXPECT_NE(ds.cached(5), nullptr);
  EXPECT_FALSE(ds.timepoint(6).ok());
  EXPECT_FALSE(ds.timepoint(-1).ok());
}

TEST(DatasetStore, PrefetchFillsTheCacheAheadAndWraps) {
  TempDir dir;
  write_series(dir, 5);
  DatasetStore store;
  auto d = store.open(dir.path().string());
  ASSERT_TRUE(d.ok());
  auto& ds = *d.value();
  EXPECT_EQ(ds.prefetch(2, 3, /*loop=*/true), 2);  // 3 and 4; wrapping to 0 finds it cached
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while ((!ds.cached(3) || !ds.cached(4)) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_NE(ds.cached(3), nullptr);
  EXPECT_NE(ds.cached(4), nullptr);
  EXPECT_EQ(ds.cached(1), nullptr);
  EXPECT_EQ(ds.prefetch(2, 2, false), 0);  // all cached already
}

TEST(DatasetStore, ConcurrentRequestsShareOneRead) {
  TempDir dir;
  write_series(dir, 4);
  DatasetStore store;
  auto d = store.open(dir.path().string());
  ASSERT_TRUE(d.ok());
  std::vector<std::thread> threads;
  std::vector<std::shared_ptr<const core::Timepoint>> got(8);
  for (int i = 0; i < 8; ++i) {
    threads.emplace_back([&, i] {
      auto tp = d.value()->timepoint(3);
      if (tp) got[static_cast<std::size_t>(i)] = tp.value();
    });
  }
  for (auto& t : threads) t.join();
  for (const auto& tp : got) {
    ASSERT_NE(tp, nullptr);
    EXPECT_EQ(tp.get(), got[0].get());  // the same object: one read, shared
  }
}

TEST(DatasetStore, BadTimepointIsAnErrorAndOthersStillWork) {
  TempDir dir;
  write_series(dir, 3);
  DatasetStore store;
  auto d = store.open(dir.path().string());
  ASSERT_TRUE(d.ok());
  test::write_bytes(dir / "cells_T1.tif", "broken");
  auto bad = d.value()->timepoint(1);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("cells_T1.tif"), std::string::npos);
  EXPECT_TRUE(d.value()->timepoint(2).ok());
}

TEST(DatasetStore, RecycledBuffersHoldOnlyTheNewTimepoint) {
  TempDir dir;
  for (int t = 0; t < 6; ++t) {
    TiffSpec s;
    s.width = s.height = 16;
    s.pages = 4;
    s.value = [t](int p, int, int x, int y) { return t * 1000 + p * 100 + x * 5 + y; };
    test::write_tiff(dir / ("cells_T" + std::to_string(t) + ".tif"), s);
  }
  StoreOptions options;
  options.cache_bytes = kTimepointBytes;  // one timepoint: every read evicts the previous one
  DatasetStore store(options);
  auto d = store.open(dir.path().string());
  ASSERT_TRUE(d.ok());
  for (int t = 1; t < 6; ++t) {
    auto tp = d.value()->timepoint(t);
    ASSERT_TRUE(tp.ok());
    const core::Volume& v = *tp.value()->channels[0];
    for (int z = 0; z < 4; ++z)
      for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) ASSERT_EQ(v.raw(x, y, z), t * 1000 + z * 100 + x * 5 + y) << "t=" << t;
  }
  EXPECT_GE(store.stats().recycled_buffers, 3u);  // evicted buffers were reused, not reallocated
}

TEST(TimepointCache, OversizedEntriesAreNotKept) {
  TimepointCache cache(100);
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(std::make_shared<core::Volume>(glm::ivec3(10, 10, 2), core::DataType::kU8));
  cache.insert({1, 0}, tp);
  EXPECT_EQ(cache.stats().entries, 0u);
  EXPECT_EQ(cache.find({1, 0}), nullptr);
}

TEST(IoThreadPool, BoundedQueueRefusesExtraWork) {
  std::atomic<bool> release{false};
  std::atomic<int> done{0};
  {
    IoThreadPool pool(1, 2);
    ASSERT_TRUE(pool.try_post([&] { while (!release) std::this_thread::yield(); ++done; }));
    // Wait until the worker holds the first task so the queue is empty.
    while (pool.queued() != 0) std::this_thread::yield();
    EXPECT_TRUE(pool.try_post([&] { ++done; }));
    EXPECT_TRUE(pool.try_post([&] { ++done; }));
    EXPECT_FALSE(pool.try_post([&] { ++done; }));
    release = true;
    while (done < 3) std::this_thread::yield();
  }
  EXPECT_EQ(done, 3);
}

}  // namespace
}  // namespace fluocast::io
