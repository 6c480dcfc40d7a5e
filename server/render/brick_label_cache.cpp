// BrickCache for label IDs (issue #9 point 5): bricks of a label volume share the channel bricks'
// budget and LRU. IDs are uploaded as R32UI, dense ones straight from the host array.
#include <algorithm>
#include <string>

#include "render/brick_cache.hpp"
#include "render/host_label_ids.hpp"

namespace fluocast::render {

core::Result<gpu::Texture> BrickCache::upload_labels(const HostLabelIds& ids, const Brick& brick) {
  const glm::ivec3 size = brick.tex_size();
  bool over_budget = false;
  auto texture = take_texture(GL_R32UI, size, brick.tex_voxels() * sizeof(std::uint32_t), over_budget);
  if (over_budget) ++stats_.over_budget;
  glTextureParameteri(texture.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(texture.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  if (const std::uint32_t* dense = ids.dense_ids(); dense != nullptr) {
    // Straight from the host array with unpack strides.
    const glm::ivec3 dims = ids.dims();
    glPixelStorei(GL_UNPACK_ROW_LENGTH, dims.x);
    glPixelStorei(GL_UNPACK_IMAGE_HEIGHT, dims.y);
    glPixelStorei(GL_UNPACK_SKIP_PIXELS, brick.tex_lo.x);
    glPixelStorei(GL_UNPACK_SKIP_ROWS, brick.tex_lo.y);
    glPixelStorei(GL_UNPACK_SKIP_IMAGES, brick.tex_lo.z);
    glTextureSubImage3D(texture.id(), 0, 0, 0, 0, size.x, size.y, size.z, GL_RED_INTEGER, GL_UNSIGNED_INT, dense);
    for (GLenum p : {GL_UNPACK_ROW_LENGTH, GL_UNPACK_IMAGE_HEIGHT, GL_UNPACK_SKIP_PIXELS, GL_UNPACK_SKIP_ROWS, GL_UNPACK_SKIP_IMAGES}) {
      glPixelStorei(p, 0);
    }
  } else {
    // Sparse IDs (a streamed channel's components): the box is gathered from the stored 32³
    // bricks into a buffer reused between uploads.
    label_scratch_.resize(brick.tex_voxels());
    ids.read_box(brick.tex_lo, size, label_scratch_);
    glTextureSubImage3D(texture.id(), 0, 0, 0, 0, size.x, size.y, size.z, GL_RED_INTEGER, GL_UNSIGNED_INT,
                        label_scratch_.data());
  }
  if (auto s = check_upload("a label brick"); !s) return s.error();
  return texture;
}

core::Result<GLuint> BrickCache::acquire_labels(const std::shared_ptr<const HostLabelIds>& ids,
                                                const BrickLayout& layout, int brick) {
  if (!ids || ids->dims() != layout.dims) {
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
    auto texture = upload_labels(*ids, b);
    if (!texture) return texture.error();
    it = admit(key, ids, std::move(texture.value()), GL_R32UI, b.tex_size(), bytes);
  } else {
    lru_.splice(lru_.begin(), lru_, it->second.recency);
  }
  it->second.generation = generation_;
  return it->second.texture.id();
}

}  // namespace fluocast::render
