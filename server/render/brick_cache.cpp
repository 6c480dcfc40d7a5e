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

core::Result<gpu::Texture> BrickCache::upload(const core::Volume& volume, const Brick& brick) {
  const glm::ivec3 size = brick.tex_size();
  const glm::ivec3 dims = volume.dims();
  const TextureFormat fmt = format_of(volume.type());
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
    erase(entry);
  }
  return stats_.bytes + incoming <= budget_bytes_;
}

core::Result<GLuint> BrickCache::acquire(const std::shared_ptr<const core::Volume>& volume, const BrickLayout& layout,
                                         int brick) {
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
    auto texture = upload(*volume, b);
    if (!texture) return texture.error();
    lru_.push_front(key);
    Entry entry;
    entry.owner = volume;
    entry.texture = std::move(texture.value());
    entry.bytes = bytes;
    entry.recency = lru_.begin();
    it = entries_.emplace(key, std::move(entry)).first;
    stats_.bytes += bytes;
    stats_.peak_bytes = std::max(stats_.peak_bytes, stats_.bytes);
    stats_.upload_bytes += bytes;
    ++stats_.uploads;
  } else {
    lru_.splice(lru_.begin(), lru_, it->second.recency);
  }
  it->second.generation = generation_;
  return it->second.texture.id();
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
}

BrickCacheStats BrickCache::stats() const {
  BrickCacheStats s = stats_;
  s.entries = entries_.size();
  return s;
}

}  // namespace fluocast::render
