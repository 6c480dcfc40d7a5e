#include "stream/encoder_pool.hpp"

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "jpeg_test_util.hpp"

namespace fluocast::stream {
namespace {

TEST(EncoderPool, EncodesEveryTaskOnPoolThreads) {
  auto pool = EncoderPool::start({.threads = 2, .queue_capacity = 64});
  ASSERT_TRUE(pool.ok());
  auto px = std::make_shared<const std::vector<std::uint8_t>>(test::gradient_rgba(64, 48));
  std::mutex m;
  std::condition_variable cv;
  int done = 0;
  int decoded_ok = 0;
  std::set<std::thread::id> ids;
  const int kTasks = 20;
  for (int i = 0; i < kTasks; ++i) {
    EncodeTask task;
    task.image = ImageView{64, 48, false, *px};
    task.params = EncodeParams{80, Subsampling::k420};
    task.keepalive = px;
    task.on_done = [&](core::Result<EncodedFrame> r) {
      test::Decoded d;
      const bool ok = r.ok() && test::decode_jpeg(*r->jpeg, d) && d.width == 64 && d.height == 48;
      std::lock_guard lock(m);
      ids.insert(std::this_thread::get_id());
      decoded_ok += ok ? 1 : 0;
      ++done;
      cv.notify_all();
    };
    ASSERT_TRUE((*pool)->try_submit(std::move(task)));
  }
  std::unique_lock lock(m);
  ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(20), [&] { return done == kTasks; }));
  EXPECT_EQ(decoded_ok, kTasks);
  EXPECT_EQ(ids.count(std::this_thread::get_id()), 0u);
}

TEST(EncoderPool, QueueIsBounded) {
  auto pool = EncoderPool::start({.threads = 1, .queue_capacity = 2});
  ASSERT_TRUE(pool.ok());
  // Block the only worker inside on_done of the first task so the queue fills up.
  std::mutex m;
  std::condition_variable cv;
  bool release = false;
  bool first_started = false;
  auto px = std::make_shared<const std::vector<std::uint8_t>>(test::gradient_rgba(16, 16));
  auto make_task = [&](bool blocking) {
    EncodeTask t;
    t.image = ImageView{16, 16, false, *px};
    t.keepalive = px;
    t.on_done = [&, blocking](core::Result<EncodedFrame>) {
      if (!blocking) return;
      std::unique_lock lock(m);
      first_started = true;
      cv.notify_all();
      cv.wait(lock, [&] { return release; });
    };
    return t;
  };
  ASSERT_TRUE((*pool)->try_submit(make_task(true)));
  {
    std::unique_lock lock(m);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(10), [&] { return first_started; }));
  }
  EXPECT_TRUE((*pool)->try_submit(make_task(false)));
  EXPECT_TRUE((*pool)->try_submit(make_task(false)));
  EXPECT_FALSE((*pool)->try_submit(make_task(false)));  // capacity 2 reached
  {
    std::lock_guard lock(m);
    release = true;
  }
  cv.notify_all();
}

TEST(EncoderPool, RejectsBadOptions) {
  EXPECT_FALSE(EncoderPool::start({.threads = 0, .queue_capacity = 4}).ok());
  EXPECT_FALSE(EncoderPool::start({.threads = 2, .queue_capacity = 0}).ok());
}

}  // namespace
}  // namespace fluocast::stream
