#pragma once
// Recycled RenderedImage buffers: acquire() hands out an image whose pixel vector keeps its
// capacity from earlier frames; dropping the last shared_ptr returns it to the pool (or frees it
// when the pool is gone or already holds `max_free` images). Thread-safe: images are released on
// encoder/network threads.
#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

#include "render/render_thread.hpp"

namespace fluocast::render {

class ImagePool : public std::enable_shared_from_this<ImagePool> {
 public:
  static std::shared_ptr<ImagePool> create(std::size_t max_free);

  // An image sized to width x height RGBA8 (contents unspecified).
  std::shared_ptr<RenderedImage> acquire(int width, int height);

  std::size_t free_count() const;
  // Images ever created (not recycled): stays flat in steady state.
  std::size_t created_count() const;

 private:
  explicit ImagePool(std::size_t max_free) : max_free_(max_free) {}
  void give_back(RenderedImage* image);

  const std::size_t max_free_;
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<RenderedImage>> free_;
  std::size_t created_ = 0;
};

}  // namespace fluocast::render
