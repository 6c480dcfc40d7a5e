#include "stream/encoder_pool.hpp"

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <optional>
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

// ClientSettings.still_codec PNG: the same pool writes lossless stills (pixels checked by the PNG
// encoder's own test); the frame says it is a PNG.
TEST(EncoderPool, LosslessTasksComeOutAsPng) {
  auto pool = EncoderPool::start({.threads = 1, .queue_capacity = 4});
  ASSERT_TRUE(pool.ok());
  auto px = std::make_shared<const std::vector<std::uint8_t>>(test::gradient_rgba(64, 48));
  std::mutex m;
  std::condition_variable cv;
  std::optional<core::Result<EncodedFrame>> lossless;
  std::optional<core::Result<EncodedFrame>> jpeg;
  for (bool png : {true, false}) {
    EncodeTask task;
    task.image = ImageView{64, 48, true, *px};
    task.params = EncodeParams{90, Subsampling::k444};
    task.params.lossless = png;
    task.keepalive = px;
    task.on_done = [&, png](core::Result<EncodedFrame> r) {
      std::lock_guard lock(m);
      (png ? lossless : jpeg) = std::move(r);
      cv.notify_all();
    };
    ASSERT_TRUE((*pool)->try_submit(std::move(task)));
  }
  std::unique_lock lock(m);
  ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(20), [&] { return lossless && jpeg; }));
  ASSERT_TRUE(lossless->ok()) << lossless->error().message;
  EXPECT_TRUE((*lossless)->png);
  EXPECT_EQ((*lossless)->width, 64);
  EXPECT_EQ((*lossless)->height, 48);
  EXPECT_EQ((*lossless)->jpeg->rfind("\x89PNG\r\n\x1a\n", 0), 0u);
  ASSERT_TRUE(jpeg->ok());
  EXPECT_FALSE((*jpeg)->png);
  test::Decoded d;
  EXPECT_TRUE(test::decode_jpeg(*(*jpeg)->jpeg, d));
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
