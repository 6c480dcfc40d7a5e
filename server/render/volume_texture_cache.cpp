#include "render/volume_texture_cache.hpp"

#include "core/streamed_volume.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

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

float stored_at(const core::Volume& v, std::size_t i, float max_finite) {
  switch (v.type()) {
    case core::DataType::kU8: return static_cast<float>(v.as<const std::uint8_t>()[i]) / 255.0f;
    case core::DataType::kU16: return static_cast<float>(v.as<const std::uint16_t>()[i]) / 65535.0f;
    case core::DataType::kF32: return finite_voxel(v.as<const float>()[i], max_finite);
  }
  return 0.0f;
}

core::Result<gpu::Texture> upload(const core::Volume& volume) {
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max_size);
  const glm::ivec3 d = volume.dims();
  if (d.x > max_size || d.y > max_size || d.z > max_size) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "volume " + std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z) +
                                " exceeds the GPU's 3D texture limit of " + std::to_string(max_size));
  }
  const TextureFormat fmt = format_of(volume.type());
  auto texture = gpu::Texture::create(GL_TEXTURE_3D);
  glTextureStorage3D(texture.id(), 1, fmt.internal_format, d.x, d.y, d.z);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  const void* pixels = volume.bytes().data();
  std::vector<float> finite;
  if (volume.type() == core::DataType::kF32) {
    // Filtering mixes neighbours, so one NaN/Inf voxel would poison its whole neighbourhood:
    // upload NaN and -Inf as 0 and +Inf as the largest finite value (a one-off copy, only when
    // the data holds such values).
    auto values = volume.as<const float>();
    if (std::any_of(values.begin(), values.end(), [](float v) { return !std::isfinite(v); })) {
      finite.assign(values.begin(), values.end());
      const float top = static_cast<float>(std::max(volume.max_value(), 0.0));
      for (float& v : finite) v = finite_voxel(v, top);
      pixels = finite.data();
    }
  }
  glTextureSubImage3D(texture.id(), 0, 0, 0, 0, d.x, d.y, d.z, fmt.format, fmt.type, pixels);
  glTextureParameteri(texture.id(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(texture.id(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(texture.id(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(texture.id(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTextureParameteri(texture.id(), GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) {
    return core::make_error(core::ErrorCode::kGpu, "uploading a volume texture failed (GL error " + std::to_string(err) + ")");
  }
  return texture;
}

}  // namespace

int occupancy_brick_size(glm::ivec3 dims) {
  for (int size : {2, 4}) {
    const glm::ivec3 bricks = (dims + (size - 1)) / size;
    if (static_cast<std::size_t>(bricks.x) * bricks.y * bricks.z <= kMaxOccupancyBricks) return size;
  }
  return kBrickSize;
}

std::vector<float> brick_min_max(const core::Volume& volume, int brick_size, glm::ivec3& brick_dims,
                                 const std::function<bool()>& cancelled) {
  const glm::ivec3 d = volume.dims();
  brick_dims = (d + (brick_size - 1)) / brick_size;
  std::vector<float> out(static_cast<std::size_t>(brick_dims.x) * brick_dims.y * brick_dims.z * 2);
  for (std::size_t i = 0; i < out.size(); i += 2) {
    out[i] = std::numeric_limits<float>::infinity();
    out[i + 1] = -std::numeric_limits<float>::infinity();
  }
  const float max_finite = static_cast<float>(std::max(volume.max_value(), 0.0));
  // Voxel v is read by samples in bricks floor((v - 1) / B) .. floor(v / B) (its filter support).
  for (int z = 0; z < d.z; ++z) {
    if (cancelled && cancelled()) {
      brick_dims = glm::ivec3(0);
      return {};
    }
    const int bz0 = std::max(0, (z - 1) / brick_size), bz1 = std::min(brick_dims.z - 1, z / brick_size);
    for (int y = 0; y < d.y; ++y) {
      const int by0 = std::max(0, (y - 1) / brick_size), by1 = std::min(brick_dims.y - 1, y / brick_size);
      for (int x = 0; x < d.x; ++x) {
        const int bx0 = std::max(0, (x - 1) / brick_size), bx1 = std::min(brick_dims.x - 1, x / brick_size);
        const float v = stored_at(volume, volume.index(x, y, z), max_finite);
        for (int bz = bz0; bz <= bz1; ++bz)
          for (int by = by0; by <= by1; ++by)
            for (int bx = bx0; bx <= bx1; ++bx) {
              const std::size_t b = ((static_cast<std::size_t>(bz) * brick_dims.y + by) * brick_dims.x + bx) * 2;
              out[b] = std::min(out[b], v);
              out[b + 1] = std::max(out[b + 1], v);
            }
      }
    }
  }
  return out;
}

core::Result<const std::vector<ChannelTexture>*> VolumeTextureCache::textures(
    const std::shared_ptr<const core::Timepoint>& timepoint) {
  ++clock_;
  auto it = entries_.find(timepoint.get());
  // The weak_ptr pins the old control block, so a live match is the same Timepoint object.
  if (it != entries_.end() && it->second.owner.expired()) {
    erase(it);
    it = entries_.end();
  }
  if (it == entries_.end()) {
    Entry entry;
    entry.owner = timepoint;
    for (const auto& volume : timepoint->channels) {
      // A streamed channel (larger than the host budget) has no voxels in memory to upload whole:
      // only the bricked path can draw it.
      if (volume->is_streamed()) return core::streamed_channel_error("this view (labels, equalization, overlays or a compute job on whole textures)");
    }
    for (const auto& volume : timepoint->channels) {
      auto texture = upload(*volume);
      if (!texture) return texture.error();
      ChannelTexture channel;
      channel.volume = std::move(texture.value());
      channel.brick_size = occupancy_brick_size(volume->dims());
      channel.brick_min_max = brick_min_max(*volume, channel.brick_size, channel.brick_dims);
      entry.bytes += volume->byte_size();
      channel.revision = ++uploads_;
      entry.textures.push_back(std::move(channel));
    }
    bytes_ += entry.bytes;
    it = entries_.emplace(timepoint.get(), std::move(entry)).first;
  }
  it->second.last_use = clock_;
  return &it->second.textures;
}

void VolumeTextureCache::erase(std::unordered_map<const core::Timepoint*, Entry>::iterator it) {
  bytes_ -= it->second.bytes;
  entries_.erase(it);
  ++evictions_;
}

std::size_t VolumeTextureCache::missing_bytes(const core::Timepoint& timepoint) const {
  if (auto it = entries_.find(&timepoint); it != entries_.end() && !it->second.owner.expired()) return 0;
  std::size_t bytes = 0;
  for (const auto& volume : timepoint.channels) bytes += volume->byte_size();
  return bytes;
}

void VolumeTextureCache::trim(std::size_t limit, const core::Timepoint* keep) {
  for (auto it = entries_.begin(); it != entries_.end();) {
    auto next = std::next(it);
    if (it->first != keep && it->second.owner.expired()) erase(it);
    it = next;
  }
  while (bytes_ > limit) {
    auto oldest = entries_.end();
    for (auto it = entries_.begin(); it != entries_.end(); ++it) {
      if (it->first == keep) continue;
      if (oldest == entries_.end() || it->second.last_use < oldest->second.last_use) oldest = it;
    }
    if (oldest == entries_.end()) break;
    erase(oldest);
  }
}

void VolumeTextureCache::evict(const core::Timepoint* keep) {
  for (auto it = entries_.begin(); it != entries_.end();) {
    auto next = std::next(it);
    if (it->first != keep && it->second.owner.expired()) erase(it);
    it = next;
  }
  while (budget_bytes_ != 0 && bytes_ > budget_bytes_ && entries_.size() > 1) {
    auto oldest = entries_.end();
    for (auto it = entries_.begin(); it != entries_.end(); ++it) {
      if (it->first == keep) continue;
      if (oldest == entries_.end() || it->second.last_use < oldest->second.last_use) oldest = it;
    }
    if (oldest == entries_.end()) break;
    erase(oldest);
  }
}

}  // namespace fluocast::render
