// BrickCache for label IDs (issue #9 point 5): bricks of a label volume share the channel bricks'
// budget and LRU. IDs are uploaded as R32UI straight from the host array with unpack strides.
#include <algorithm>
#include <string>

#include "render/brick_cache.hpp"

namespace fluocast::render {

core::Result<gpu::Texture> BrickCache::upload_labels(const std::vector<std::uint32_t>& ids, glm::ivec3 dims,
                                                     const Brick& brick) {
  const glm::ivec3 size = brick.tex_size();
  bool over_budget = false;
  auto texture = take_texture(GL_R32UI, size, brick.tex_voxels() * sizeof(std::uint32_t), over_budget);
  if (over_budget) ++stats_.over_budget;
  glTextureParameteri(texture.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(texture.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, dims.x);
  glPixelStorei(GL_UNPACK_IMAGE_HEIGHT, dims.y);
  glPixelStorei(GL_UNPACK_SKIP_PIXELS, brick.tex_lo.x);
  glPixelStorei(GL_UNPACK_SKIP_ROWS, brick.tex_lo.y);
  glPixelStorei(GL_UNPACK_SKIP_IMAGES, brick.tex_lo.z);
  glTextureSubImage3D(texture.id(), 0, 0, 0, 0, size.x, size.y, size.z, GL_RED_INTEGER, GL_UNSIGNED_INT, ids.data());
  for (GLenum p : {GL_UNPACK_ROW_LENGTH, GL_UNPACK_IMAGE_HEIGHT, GL_UNPACK_SKIP_PIXELS, GL_UNPACK_SKIP_ROWS, GL_UNPACK_SKIP_IMAGES}) {
    glPixelStorei(p, 0);
  }
  if (auto s = check_upload("a label brick"); !s) return s.error();
  return texture;
}

core::Result<GLuint> BrickCache::acquire_labels(const std::shared_ptr<const std::vector<std::uint32_t>>& ids,
                                                const BrickLayout& layout, int brick) {
  const std::size_t voxels = static_cast<std::size_t>(layout.dims.x) * static_cast<std::size_t>(layout.dims.y) *
                             static_cast<std::size_t>(layout.dims.z);
  if (!ids || ids->size() != voxels) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the label volume does not match the channel's size");
  }
  const Key key{ids.get(), layout.core_size, brick};
  auto it = entries_.find(key);
  if (it != entries_.end() && it->second.owner.expired()) {  // old IDs at a reused address
    erase(it);
    it = entries_.end();
  }
  if (it == entries_.end()) {
    const Brick& b = layout.bricks.at(static_cast<std::size_t>(brick));
    const std::size_t bytes = b.tex_voxels() * sizeof(std::uint32_t);
    auto texture = upload_labels(*ids, layout.dims, b);
    if (!texture) return texture.error();
    it = admit(key, ids, std::move(texture.value()), GL_R32UI, b.tex_size(), bytes);
  } else {
    lru_.splice(lru_.begin(), lru_, it->second.recency);
  }
  it->second.generation = generation_;
  return it->second.texture.id();
}

}  // namespace fluocast::render
