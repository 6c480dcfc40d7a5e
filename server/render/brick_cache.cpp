#include "render/brick_cache.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "render/volume_texture_cache.hpp"

namespace fluocast::render {

namespace {

struct TextureFormat {
  GLenum internal_format;
  GLenum format;
  GLenum type;
};

TextureFormat format_of(core::DataType type) {
  switch (type) {
    case core::DataType::kU8: return {GL_R8, GL_RED, GL_UNSIGNED_BYTE};
    case core::DataType::kU16: return {GL_R16, GL_RED, GL_UNSIGNED_SHORT};
    case core::DataType::kF32: return {GL_R32F, GL_RED, GL_FLOAT};
  }
  return {GL_R8, GL_RED, GL_UNSIGNED_BYTE};
}

}  // namespace

void BrickCache::erase_host(HostMap::iterator it) {
  stats_.host_bytes -= it->second.bytes->size();
  host_lru_.erase(it->second.recency);
  host_entries_.erase(it);
}

core::Result<std::shared_ptr<const std::vector<std::byte>>> BrickCache::host_brick(
    const std::shared_ptr<const core::Volume>& owner, const Brick& brick, const Key& key, float* read_range) {
  const core::Volume& volume = *owner;
  if (auto it = host_entries_.find(key); it != host_entries_.end()) {
    if (!it->second.owner.expired()) {
      host_lru_.splice(host_lru_.begin(), host_lru_, it->second.recency);
      return it->second.bytes;
    }
    erase_host(it);  // a dead volume's brick at a reused address
  }
  const std::size_t bytes = brick.tex_voxels() * core::bytes_per_voxel(volume.type());
  // Room first, so the host never holds more than the budget plus the brick being read.
  while (!host_lru_.empty() && stats_.host_bytes + bytes > host_budget_bytes_) erase_host(host_entries_.find(host_lru_.back()));
  auto data = std::make_shared<std::vector<std::byte>>(bytes);
  stats_.host_peak_bytes = std::max(stats_.host_peak_bytes, stats_.host_bytes + bytes);
  ++stats_.host_reads;
  if (auto s = volume.read_box(brick.tex_lo, brick.tex_size(), *data); !s) {
    ++stats_.host_read_errors;
    return core::make_error(s.error().code, "reading a brick of a channel streamed from disk failed: " + s.error().message);
  }
  if (volume.type() == core::DataType::kF32) {
    // The GPU sees non-finite values mapped, as for in-memory volumes.
    const float top = static_cast<float>(std::max(volume.max_value(), 0.0));
    float* values = reinterpret_cast<float*>(data->data());
    for (std::size_t i = 0; i < brick.tex_voxels(); ++i) values[i] = finite_voxel(values[i], top);
  }
  if (read_range != nullptr) {
    const auto range = box_value_range(*data, volume.type());
    read_range[0] = range[0];
    read_range[1] = range[1];
  }
  std::shared_ptr<const std::vector<std::byte>> shared = std::move(data);
  if (stats_.host_bytes + bytes <= host_budget_bytes_) {
    host_lru_.push_front(key);
    host_entries_.emplace(key, HostEntry{owner, shared, host_lru_.begin()});
    stats_.host_bytes += bytes;
  }
  return shared;
}

core::Result<gpu::Texture> BrickCache::upload(const std::shared_ptr<const core::Volume>& owner, const Brick& brick,
                                              const Key& key, float* read_range) {
  const core::Volume& volume = *owner;
  const glm::ivec3 size = brick.tex_size();
  const glm::ivec3 dims = volume.dims();
  const TextureFormat fmt = format_of(volume.type());
  if (volume.is_streamed()) {
    // Read (or reuse) the brick's box on the host, then upload it densely.
    auto host = host_brick(owner, brick, key, read_range);
    if (!host) return host.error();
    auto texture = gpu::Texture::create(GL_TEXTURE_3D);
    glTextureStorage3D(texture.id(), 1, fmt.internal_format, size.x, size.y, size.z);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTextureSubImage3D(texture.id(), 0, 0, 0, 0, size.x, size.y, size.z, fmt.format, fmt.type, host.value()->data());
    if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) {
      return core::make_error(core::ErrorCode::kGpu, "uploading a brick failed (GL error " + std::to_string(err) + ")");
    }
    return texture;
  }
  auto texture = gpu::Texture::create(GL_TEXTURE_3D);
  glTextureStorage3D(texture.id(), 1, fmt.internal_format, size.x, size.y, size.z);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  if (volume.type() == core::DataType::kF32) {
    // Same NaN/Inf mapping as the whole-volume upload, so filtering never spreads them.
    const auto values = volume.as<const float>();
    const float top = static_cast<float>(std::max(volume.max_value(), 0.0));
    float_scratch_.resize(brick.tex_voxels());
    std::size_t i = 0;
    for (int z = brick.tex_lo.z; z < brick.tex_hi.z; ++z)
      for (int y = brick.tex_lo.y; y < brick.tex_hi.y; ++y)
        for (int x = brick.tex_lo.x; x < brick.tex_hi.x; ++x) float_scratch_[i++] = finite_voxel(values[volume.index(x, y, z)], top);
    glTextureSubImage3D(texture.id(), 0, 0, 0, 0, size.x, size.y, size.z, fmt.format, fmt.type, float_scratch_.data());
  } else {
    // Straight from the host volume: the unpack state walks the sub-box.
    glPixelStorei(GL_UNPACK_ROW_LENGTH, dims.x);
    glPixelStorei(GL_UNPACK_IMAGE_HEIGHT, dims.y);
    glPixelStorei(GL_UNPACK_SKIP_PIXELS, brick.tex_lo.x);
    glPixelStorei(GL_UNPACK_SKIP_ROWS, brick.tex_lo.y);
    glPixelStorei(GL_UNPACK_SKIP_IMAGES, brick.tex_lo.z);
    glTextureSubImage3D(texture.id(), 0, 0, 0, 0, size.x, size.y, size.z, fmt.format, fmt.type, volume.bytes().data());
    for (GLenum p : {GL_UNPACK_ROW_LENGTH, GL_UNPACK_IMAGE_HEIGHT, GL_UNPACK_SKIP_PIXELS, GL_UNPACK_SKIP_ROWS, GL_UNPACK_SKIP_IMAGES}) {
      glPixelStorei(p, 0);
    }
  }
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) {
    return core::make_error(core::ErrorCode::kGpu, "uploading a brick failed (GL error " + std::to_string(err) + ")");
  }
  return texture;
}

void BrickCache::erase(Map::iterator it) {
  stats_.bytes -= it->second.bytes;
  lru_.erase(it->second.recency);
  entries_.erase(it);
  ++stats_.evictions;
}

bool BrickCache::make_room(std::size_t incoming) {
  if (budget_bytes_ == 0) return true;
  // Walk from the oldest end; `it` is the node after the candidate, so erasing keeps it valid.
  auto it = lru_.end();
  while (stats_.bytes + incoming > budget_bytes_ && it != lru_.begin()) {
    const auto candidate = std::prev(it);
    auto entry = entries_.find(*candidate);
    if (entry->second.generation == generation_) {  // pinned: bound for this pass
      it = candidate;
      continue;
    }
    evicted_since_flush_ += entry->second.bytes;
    erase(entry);
  }
  // A deleted texture lives on until the commands that use it have run, so bricks evicted within
  // one frame would otherwise all stay allocated until its end (a whole volume's worth on a
  // long frame): waiting for the queued passes lets the driver free them, bounding that to
  // about half the budget more (glFlush alone left ~2x as much alive on a loaded llvmpipe).
  if (evicted_since_flush_ >= budget_bytes_ / 2) {
    glFinish();
    evicted_since_flush_ = 0;
  }
  return stats_.bytes + incoming <= budget_bytes_;
}

core::Result<GLuint> BrickCache::acquire(const std::shared_ptr<const core::Volume>& volume, const BrickLayout& layout,
                                         int brick, float* read_range) {
  const Key key{volume.get(), layout.core_size, brick};
  auto it = entries_.find(key);
  if (it != entries_.end() && it->second.owner.expired()) {  // an old volume at a reused address
    erase(it);
    it = entries_.end();
  }
  if (it == entries_.end()) {
    const Brick& b = layout.bricks.at(static_cast<std::size_t>(brick));
    const std::size_t bytes = b.tex_voxels() * core::bytes_per_voxel(volume->type());
    if (!make_room(bytes)) ++stats_.over_budget;
    auto texture = upload(volume, b, key, read_range);
    if (!texture) return texture.error();
    it = admit(key, volume, std::move(texture.value()), bytes);
  } else {
    lru_.splice(lru_.begin(), lru_, it->second.recency);
  }
  it->second.generation = generation_;
  return it->second.texture.id();
}

BrickCache::Map::iterator BrickCache::admit(const Key& key, std::weak_ptr<const void> owner, gpu::Texture texture,
                                            std::size_t bytes) {
  lru_.push_front(key);
  Entry entry;
  entry.owner = std::move(owner);
  entry.texture = std::move(texture);
  entry.bytes = bytes;
  entry.recency = lru_.begin();
  stats_.bytes += bytes;
  stats_.peak_bytes = std::max(stats_.peak_bytes, stats_.bytes);
  stats_.upload_bytes += bytes;
  ++stats_.uploads;
  return entries_.emplace(key, std::move(entry)).first;
}

void BrickCache::trim(std::size_t limit) {
  next_brick();
  while (stats_.bytes > limit && !lru_.empty()) erase(entries_.find(lru_.back()));
}

void BrickCache::drop_expired() {
  for (auto it = entries_.begin(); it != entries_.end();) {
    auto next = std::next(it);
    if (it->second.owner.expired()) erase(it);
    it = next;
  }
  for (auto it = host_entries_.begin(); it != host_entries_.end();) {
    auto next = std::next(it);
    if (it->second.owner.expired()) erase_host(it);
    it = next;
  }
}

BrickCacheStats BrickCache::stats() const {
  BrickCacheStats s = stats_;
  s.entries = entries_.size();
  return s;
}

}  // namespace fluocast::render
