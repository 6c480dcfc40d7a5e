#pragma once
// A small fixed pool of encoder threads, each with its own JpegEncoder (own tjhandle), fed by a
// bounded queue. try_submit() refuses work when the queue is full instead of growing it; callers
// (one in-flight frame per session) treat a refusal as a dropped frame.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/result.hpp"
#include "stream/image_view.hpp"
#include "stream/jpeg_encoder.hpp"

namespace fluocast::stream {

struct EncodeTask {
  ImageView image;
  EncodeParams params;
  std::shared_ptr<const void> keepalive;  // owns the pixels `image` points into
  // Runs on an encoder thread: hand the result off (post to a strand), never block.
  std::function<void(core::Result<EncodedFrame>)> on_done;
};

struct EncoderPoolOptions {
  int threads = 2;
  std::size_t queue_capacity = 16;
};

class EncoderPool {
 public:
  static core::Result<std::unique_ptr<EncoderPool>> start(const EncoderPoolOptions& options = {});
  ~EncoderPool();  // finishes queued tasks, then joins
  EncoderPool(const EncoderPool&) = delete;
  EncoderPool& operator=(const EncoderPool&) = delete;

  bool try_submit(EncodeTask task);
  int thread_count() const { return static_cast<int>(threads_.size()); }

 private:
  explicit EncoderPool(std::size_t capacity) : capacity_(capacity) {}
  void run(JpegEncoder encoder);

  const std::size_t capacity_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<EncodeTask> queue_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace fluocast::stream
