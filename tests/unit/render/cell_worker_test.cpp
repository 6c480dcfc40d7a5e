// The occupancy cells of in-memory channels computed off the render thread (render/cell_worker.hpp):
// the worker's cells are the CPU twin's (reference_cells), it holds at most its bound of jobs, a
// volume gone before the worker reaches it is dropped unread, and destroying it while a job is
// held up (a gate) or computing returns without a result.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <future>
#include <memory>
#include <mutex>
#include <random>
#include <stop_token>
#include <vector>

#include "reference/render/reference_cells.hpp"
#include "render/cell_worker.hpp"

namespace fluocast::render {
namespace {

std::shared_ptr<core::Volume> random_u16(glm::ivec3 dims, unsigned seed) {
  auto v = std::make_shared<core::Volume>(dims, core::DataType::kU16);
  std::mt19937 rng(seed);
  for (auto& x : v->as<std::uint16_t>()) x = static_cast<std::uint16_t>(rng() % 4096u);
  v->compute_range();
  return v;
}

// A gate the tests open; it also opens at the worker's stop (shutdown).
struct Gate {
  std::mutex mutex;
  std::condition_variable_any changed;
  bool open = false;
  int reached = 0;
  void pass(std::stop_token stop) {
    std::unique_lock lock(mutex);
    ++reached;
    changed.notify_all();
    changed.wait(lock, stop, [&] { return open; });
  }
  void wait_reached(int n) {
    std::unique_lock lock(mutex);
    changed.wait(lock, [&] { return reached >= n; });
  }
  void release() {
    std::lock_guard lock(mutex);
    open = true;
    changed.notify_all();
  }
};

// Collects until `n` results have arrived (the posted hook wakes it: no polling).
struct Posted {
  std::mutex mutex;
  std::condition_variable changed;
  int count = 0;
  void post() {
    std::lock_guard lock(mutex);
    ++count;
    changed.notify_all();
  }
  bool wait(int n) {
    std::unique_lock lock(mutex);
    return changed.wait_for(lock, std::chrono::seconds(60), [&] { return count >= n; });
  }
};

TEST(CellWorker, ComputesTheTwinsCells) {
  Posted posted;
  CellWorker worker(4, CellWorkerHooks{nullptr, [&] { posted.post(); }});
  const auto volume = random_u16({37, 21, 19}, 3);
  for (std::uint64_t ticket = 1; ticket <= 2; ++ticket) {
    ASSERT_TRUE(worker.submit(CellJob{ticket, volume, ticket == 1 ? 2 : 4}));
  }
  ASSERT_TRUE(posted.wait(2));
  std::vector<CellResult> results;
  worker.collect(results);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_EQ(worker.in_flight(), 0u);
  for (const CellResult& r : results) {
    const auto twin = reference::reference_cells(*volume, r.ticket == 1 ? 2 : 4);
    ASSERT_EQ(r.dims, twin.dims);
    ASSERT_EQ(r.min_max.size(), twin.lo.size() * 2);
    for (std::size_t c = 0; c < twin.lo.size(); ++c) {
      ASSERT_NEAR(r.min_max[c * 2], twin.lo[c], 1e-6) << "cell " << c;
      ASSERT_NEAR(r.min_max[c * 2 + 1], twin.hi[c], 1e-6) << "cell " << c;
    }
  }
}

TEST(CellWorker, HoldsAtMostItsBoundAndDropsVolumesGoneUnread) {
  Gate gate;
  Posted posted;
  CellWorker worker(2, CellWorkerHooks{[&](std::stop_token stop) { gate.pass(stop); }, [&] { posted.post(); }});
  auto kept = random_u16({16, 16, 8}, 1);
  auto gone = random_u16({16, 16, 8}, 2);
  ASSERT_TRUE(worker.submit(CellJob{1, gone, 2}));
  ASSERT_TRUE(worker.submit(CellJob{2, kept, 2}));
  EXPECT_FALSE(worker.submit(CellJob{3, kept, 2})) << "a third job over a bound of 2";
  gate.wait_reached(1);  // the worker holds job 1 (weakly) at the gate
  gone.reset();
  gate.release();
  ASSERT_TRUE(posted.wait(2));
  std::vector<CellResult> results;
  worker.collect(results);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_EQ(results[0].ticket, 1u);
  EXPECT_TRUE(results[0].min_max.empty()) << "the volume went away before it was read";
  EXPECT_EQ(results[1].ticket, 2u);
  EXPECT_FALSE(results[1].min_max.empty());
  EXPECT_TRUE(worker.submit(CellJob{3, kept, 2})) << "collected jobs free their places";
}

TEST(CellWorker, DestroyingWhileAJobIsHeldUpReturns) {
  Gate gate;
  int posted = 0;
  auto volume = random_u16({16, 16, 8}, 4);
  {
    CellWorker worker(2, CellWorkerHooks{[&](std::stop_token stop) { gate.pass(stop); }, [&] { ++posted; }});
    ASSERT_TRUE(worker.submit(CellJob{1, volume, 2}));
    ASSERT_TRUE(worker.submit(CellJob{2, volume, 2}));
    gate.wait_reached(1);
  }  // never opened: only the stop lets the worker go
  EXPECT_EQ(posted, 0);
  EXPECT_EQ(volume.use_count(), 1) << "the worker let the volume go";
}

TEST(CellWorker, DestroyingMidComputationReturns) {
  // 64 MiB: the worker is still in its pass when the destructor stops it (or just done: either way
  // the destructor returns and the volume is released).
  auto volume = random_u16({512, 512, 128}, 5);
  std::promise<void> started;
  {
    CellWorker worker(1, CellWorkerHooks{[&](std::stop_token) { started.set_value(); }, nullptr});
    ASSERT_TRUE(worker.submit(CellJob{1, volume, 8}));
    started.get_future().wait();
  }
  EXPECT_EQ(volume.use_count(), 1);
}

}  // namespace
}  // namespace fluocast::render
