#include "render/image_pool.hpp"

namespace fluocast::render {

std::shared_ptr<ImagePool> ImagePool::create(std::size_t max_free) {
  return std::shared_ptr<ImagePool>(new ImagePool(max_free));
}

std::shared_ptr<RenderedImage> ImagePool::acquire(int width, int height) {
  std::unique_ptr<RenderedImage> image;
  {
    std::lock_guard lock(mutex_);
    if (!free_.empty()) {
      image = std::move(free_.back());
      free_.pop_back();
    } else {
      ++created_;
    }
  }
  if (!image) image = std::make_unique<RenderedImage>();
  image->width = width;
  image->height = height;
  image->bottom_up = true;
  image->render_ms = 0.0;
  image->scene_revision = 0;
  image->raw.clear();
  image->rgba.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 4u);
  std::weak_ptr<ImagePool> pool = weak_from_this();
  return std::shared_ptr<RenderedImage>(image.release(), [pool](RenderedImage* released) {
    if (auto owner = pool.lock()) {
      owner->give_back(released);
    } else {
      delete released;
    }
  });
}

void ImagePool::give_back(RenderedImage* image) {
  std::unique_ptr<RenderedImage> owned(image);
  std::lock_guard lock(mutex_);
  if (free_.size() < max_free_) free_.push_back(std::move(owned));
}

std::size_t ImagePool::free_count() const {
  std::lock_guard lock(mutex_);
  return free_.size();
}

std::size_t ImagePool::created_count() const {
  std::lock_guard lock(mutex_);
  return created_;
}

}  // namespace fluocast::render
