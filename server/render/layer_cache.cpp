#include "render/layer_cache.hpp"

#include <string>

namespace fluocast::render {

core::Result<FloatTarget> make_float_target(int width, int height) {
  FloatTarget t;
  t.width = width;
  t.height = height;
  t.texture = gpu::Texture::create(GL_TEXTURE_2D);
  glTextureStorage2D(t.texture.id(), 1, GL_RGBA32F, width, height);
  glTextureParameteri(t.texture.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(t.texture.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  t.framebuffer = gpu::Framebuffer::create();
  glNamedFramebufferTexture(t.framebuffer.id(), GL_COLOR_ATTACHMENT0, t.texture.id(), 0);
  if (glCheckNamedFramebufferStatus(t.framebuffer.id(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    gpu::take_gl_error();
    return core::make_error(core::ErrorCode::kGpu,
                            "float image " + std::to_string(width) + "x" + std::to_string(height) + " is incomplete");
  }
  return t;
}

core::Result<LayerCache::Entry*> LayerCache::acquire(std::uint64_t key, int slot, int width, int height,
                                                     const FrameSetup& signature,
                                                     const std::shared_ptr<const core::Timepoint>& timepoint,
                                                     std::uint64_t frame, bool& hit) {
  hit = false;
  for (auto it = entries_.begin(); it != entries_.end(); ++it) {
    if (it->key != key || it->slot != slot) continue;
    if (it->target.width == width && it->target.height == height) {
      it->frame = frame;
      hit = it->valid && !it->timepoint.expired() && it->timepoint.lock() == timepoint && it->signature == signature;
      return &*it;
    }
    bytes_ -= it->target.bytes();
    entries_.erase(it);
    break;
  }
  auto target = make_float_target(width, height);
  if (!target) return target.error();
  Entry& e = entries_.emplace_back();
  e.key = key;
  e.slot = slot;
  e.target = std::move(target.value());
  e.frame = frame;
  bytes_ += e.target.bytes();
  return &e;
}

void LayerCache::fill(Entry& entry, const FrameSetup& signature, const std::shared_ptr<const core::Timepoint>& timepoint) {
  entry.valid = true;
  entry.signature = signature;
  entry.timepoint = timepoint;
}

void LayerCache::trim(std::uint64_t frame) {
  while (bytes_ > budget_bytes_) {
    auto oldest = entries_.end();
    for (auto it = entries_.begin(); it != entries_.end(); ++it) {
      if (it->frame < frame && (oldest == entries_.end() || it->frame < oldest->frame)) oldest = it;
    }
    if (oldest == entries_.end()) return;
    bytes_ -= oldest->target.bytes();
    entries_.erase(oldest);
  }
}

void LayerCache::forget(std::uint64_t key) {
  for (auto it = entries_.begin(); it != entries_.end();) {
    if (it->key == key) {
      bytes_ -= it->target.bytes();
      it = entries_.erase(it);
    } else {
      ++it;
    }
  }
}

}  // namespace fluocast::render
