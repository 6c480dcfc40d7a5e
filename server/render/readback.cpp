#include "render/readback.hpp"

#include <cstring>
#include <string>

namespace fluocast::render {

int Readback::free_slot() const {
  for (int i = 0; i < kSlots; ++i) {
    if (!slots_[static_cast<std::size_t>(i)].busy) return i;
  }
  return -1;
}

core::Status Readback::start(int slot_index, GLuint framebuffer, int width, int height) {
  Slot& slot = slots_[static_cast<std::size_t>(slot_index)];
  const std::size_t bytes = static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 4u;
  if (slot.capacity < bytes) {
    // Grows only: steady-state frames reuse the buffer.
    slot.pbo = gpu::Buffer::create();
    glNamedBufferStorage(slot.pbo.id(), static_cast<GLsizeiptr>(bytes), nullptr, GL_MAP_READ_BIT);
    slot.capacity = bytes;
  }
  glNamedFramebufferReadBuffer(framebuffer, GL_COLOR_ATTACHMENT0);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, slot.pbo.id());
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  slot.fence = gpu::Fence::insert();
  glFlush();  // the fence must reach the GPU before anyone waits for it
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) {
    slot.fence.reset();
    return core::make_error(core::ErrorCode::kGpu, "starting readback failed (GL error " + std::to_string(err) + ")");
  }
  slot.busy = true;
  slot.width = width;
  slot.height = height;
  return {};
}

bool Readback::ready(int slot_index, std::uint64_t timeout_ns) {
  return slots_[static_cast<std::size_t>(slot_index)].fence.wait(timeout_ns);
}

core::Result<std::shared_ptr<RenderedImage>> Readback::finish(int slot_index, ImagePool& pool) {
  Slot& slot = slots_[static_cast<std::size_t>(slot_index)];
  slot.busy = false;
  slot.fence.reset();
  const std::size_t bytes = static_cast<std::size_t>(slot.width) * static_cast<std::size_t>(slot.height) * 4u;
  const void* mapped = glMapNamedBufferRange(slot.pbo.id(), 0, static_cast<GLsizeiptr>(bytes), GL_MAP_READ_BIT);
  if (mapped == nullptr) {
    gpu::take_gl_error();
    return core::make_error(core::ErrorCode::kGpu, "mapping the readback buffer failed");
  }
  auto image = pool.acquire(slot.width, slot.height);
  std::memcpy(image->rgba.data(), mapped, bytes);
  glUnmapNamedBuffer(slot.pbo.id());
  return image;
}

void Readback::cancel(int slot_index) {
  Slot& slot = slots_[static_cast<std::size_t>(slot_index)];
  slot.busy = false;
  slot.fence.reset();
}

}  // namespace fluocast::render
