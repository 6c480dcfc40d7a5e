#include "render/job_queue.hpp"

#include <gtest/gtest.h>

#include <string>
#include <thread>

namespace fluocast::render {
namespace {

using Queue = JobQueue<std::string>;

TEST(JobQueue, NewerJobReplacesThePendingOneOfTheSameKey) {
  Queue q(8);
  std::string a = "a1";
  std::string b = "a2";
  EXPECT_EQ(q.push(1, a), Queue::Push::kQueued);
  EXPECT_EQ(q.push(1, b), Queue::Push::kReplaced);
  EXPECT_EQ(q.size(), 1u);
  EXPECT_EQ(q.replaced(), 1u);
  auto job = q.pop(false);
  ASSERT_TRUE(job);
  EXPECT_EQ(job->first, 1u);
  EXPECT_EQ(job->second, "a2");
  EXPECT_FALSE(q.pop(false));
}

TEST(JobQueue, KeysAreServedRoundRobinAfterTheLastServedKey) {
  Queue q(8);
  for (std::uint64_t k : {5u, 2u, 9u}) {
    std::string j = std::to_string(k);
    q.push(k, j);
  }
  EXPECT_EQ(q.pop(false)->first, 2u);
  // Key 2 comes back at once (a busy session), but 5 and 9 are next.
  std::string again = "2b";
  q.push(2, again);
  EXPECT_EQ(q.pop(false)->first, 5u);
  EXPECT_EQ(q.pop(false)->first, 9u);
  EXPECT_EQ(q.pop(false)->first, 2u);
}

TEST(JobQueue, IsBoundedByDistinctKeysAndLeavesRefusedJobsWithTheCaller) {
  Queue q(2);
  std::string a = "a", b = "b", c = "c", b2 = "b2";
  EXPECT_EQ(q.push(1, a), Queue::Push::kQueued);
  EXPECT_EQ(q.push(2, b), Queue::Push::kQueued);
  EXPECT_EQ(q.push(3, c), Queue::Push::kFull);
  EXPECT_EQ(c, "c") << "the refused job stays with the caller";
  EXPECT_EQ(q.push(2, b2), Queue::Push::kReplaced) << "a pending key may still be updated";
}

TEST(JobQueue, ForgetDropsTheKey) {
  Queue q(4);
  std::string a = "a";
  q.push(7, a);
  EXPECT_TRUE(q.forget(7));
  EXPECT_FALSE(q.forget(7));
  EXPECT_FALSE(q.pop(false));
}

TEST(JobQueue, CloseWakesAWaiterAndRefusesLaterJobs) {
  Queue q(4);
  std::thread waiter([&] { EXPECT_FALSE(q.pop(true)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  q.close();
  waiter.join();
  std::string late = "late";
  EXPECT_EQ(q.push(1, late), Queue::Push::kClosed);
  EXPECT_TRUE(q.closed());
}

}  // namespace
}  // namespace fluocast::render
