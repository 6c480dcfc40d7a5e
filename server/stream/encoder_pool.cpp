#include "stream/encoder_pool.hpp"

#include <chrono>
#include <utility>

#include "stream/png_encoder.hpp"

namespace fluocast::stream {

namespace {

// Lossless stills (ClientSettings.still_codec PNG): libpng in the encoder thread, like JPEG.
core::Result<EncodedFrame> encode_lossless(const ImageView& image) {
  const auto start = std::chrono::steady_clock::now();
  auto png = encode_png(image);
  if (!png) return png.error();
  EncodedFrame frame;
  frame.jpeg = std::make_shared<const std::string>(std::move(*png));
  frame.png = true;
  frame.width = image.width;
  frame.height = image.height;
  frame.quality = 0;  // not a JPEG
  frame.subsampling = Subsampling::k444;
  frame.encode_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return frame;
}

}  // namespace

core::Result<std::unique_ptr<EncoderPool>> EncoderPool::start(const EncoderPoolOptions& options) {
  if (options.threads < 1 || options.threads > 64 || options.queue_capacity < 1) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "encoder pool needs 1..64 threads and a queue");
  }
  std::unique_ptr<EncoderPool> pool(new EncoderPool(options.queue_capacity));
  // Create every handle before any thread starts, so a failure leaves nothing running.
  std::vector<JpegEncoder> encoders;
  encoders.reserve(static_cast<std::size_t>(options.threads));
  for (int i = 0; i < options.threads; ++i) {
    auto encoder = JpegEncoder::create();
    if (!encoder) return encoder.error();
    encoders.push_back(std::move(encoder).value());
  }
  for (auto& encoder : encoders) {
    pool->threads_.emplace_back([p = pool.get(), e = std::move(encoder)]() mutable { p->run(std::move(e)); });
  }
  return pool;
}

EncoderPool::~EncoderPool() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  for (auto& t : threads_) t.join();
}

bool EncoderPool::try_submit(EncodeTask task) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ || queue_.size() >= capacity_) return false;
    queue_.push_back(std::move(task));
  }
  wake_.notify_one();
  return true;
}

void EncoderPool::run(JpegEncoder encoder) {
  for (;;) {
    EncodeTask task;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping and drained
      task = std::move(queue_.front());
      queue_.pop_front();
    }
    auto result = task.params.lossless ? encode_lossless(task.image) : encoder.encode(task.image, task.params);
    task.keepalive.reset();  // pixels may return to their pool before the hand-off
    if (task.on_done) task.on_done(std::move(result));
  }
}

}  // namespace fluocast::stream
