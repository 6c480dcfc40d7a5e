#pragma once
// Recycles voxel buffers of timepoints nobody uses any more (evicted from the cache, released
// by every session), so the next read writes into memory that is already mapped instead of
// faulting in and zeroing fresh pages. Bounded: at most max_bytes are kept idle.
#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

#include "core/volume.hpp"

namespace fluocast::io {

class BufferPool : public std::enable_shared_from_this<BufferPool> {
 public:
  explicit BufferPool(std::size_t max_bytes) : max_bytes_(max_bytes) {}

  // A volume whose storage comes from the pool when a buffer of the right size is idle, and
  // returns to it when the last reference drops. The caller writes every voxel.
  std::shared_ptr<core::Volume> make_volume(glm::ivec3 dims, core::DataType type, glm::dvec3 spacing_um);

  std::size_t idle_bytes() const;
  std::size_t reused() const;

 private:
  void give_back(std::vector<std::byte> buffer);

  const std::size_t max_bytes_;
  mutable std::mutex mutex_;
  std::vector<std::vector<std::byte>> idle_;
  std::size_t idle_bytes_ = 0;
  std::size_t reused_ = 0;
};

// A volume from `pool` (contents unspecified: the caller writes every voxel), or a plain
// zeroed one when there is no pool.
std::shared_ptr<core::Volume> make_volume(const std::shared_ptr<BufferPool>& pool, glm::ivec3 dims, core::DataType type,
                                          glm::dvec3 spacing_um);

}  // namespace fluocast::io
