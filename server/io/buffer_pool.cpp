#include "io/buffer_pool.hpp"

namespace fluocast::io {

std::shared_ptr<core::Volume> BufferPool::make_volume(glm::ivec3 dims, core::DataType type, glm::dvec3 spacing_um) {
  const std::size_t needed = static_cast<std::size_t>(dims.x) * dims.y * dims.z * core::bytes_per_voxel(type);
  std::vector<std::byte> storage;
  {
    std::lock_guard lock(mutex_);
    for (auto it = idle_.begin(); it != idle_.end(); ++it) {
      if (it->size() == needed) {
        storage = std::move(*it);
        idle_.erase(it);
        idle_bytes_ -= needed;
        ++reused_;
        break;
      }
    }
  }
  std::weak_ptr<BufferPool> weak = weak_from_this();
  return std::shared_ptr<core::Volume>(new core::Volume(dims, type, spacing_um, std::move(storage)),
                                       [weak](core::Volume* volume) {
                                         if (auto pool = weak.lock()) pool->give_back(volume->release_bytes());
                                         delete volume;
                                       });
}

void BufferPool::give_back(std::vector<std::byte> buffer) {
  std::lock_guard lock(mutex_);
  if (buffer.empty() || idle_bytes_ + buffer.size() > max_bytes_) return;  // freed normally
  idle_bytes_ += buffer.size();
  idle_.push_back(std::move(buffer));
}

std::size_t BufferPool::idle_bytes() const {
  std::lock_guard lock(mutex_);
  return idle_bytes_;
}

std::size_t BufferPool::reused() const {
  std::lock_guard lock(mutex_);
  return reused_;
}

std::shared_ptr<core::Volume> make_volume(const std::shared_ptr<BufferPool>& pool, glm::ivec3 dims, core::DataType type,
                                          glm::dvec3 spacing_um) {
  if (pool) return pool->make_volume(dims, type, spacing_um);
  return std::make_shared<core::Volume>(dims, type, spacing_um);
}

}  // namespace fluocast::io
