#pragma once
// Asynchronous readback (STYLE.md "Threads and lifetimes" 5): glReadPixels into one of a small
// ring of pixel-pack buffers, a fence after it, and the copy into a pooled image only once the
// fence has signalled, so the render thread can start the next frame meanwhile. GL thread only.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "core/result.hpp"
#include "gpu/gl_objects.hpp"
#include "render/image_pool.hpp"

namespace fluocast::render {

class Readback {
 public:
  static constexpr int kSlots = 2;

  // A free slot index, or -1 when every slot is in flight.
  int free_slot() const;
  // Starts copying the RGBA8 colour attachment 0 of `framebuffer` into slot `slot`.
  core::Status start(int slot, GLuint framebuffer, int width, int height);
  // Polls (timeout 0) or waits up to timeout_ns for the slot's fence.
  bool ready(int slot, std::uint64_t timeout_ns);
  // Copies the finished slot into a pooled image and frees the slot.
  core::Result<std::shared_ptr<RenderedImage>> finish(int slot, ImagePool& pool);
  // Abandons an in-flight slot (shutdown, failed frames).
  void cancel(int slot);

 private:
  struct Slot {
    gpu::Buffer pbo;
    std::size_t capacity = 0;
    gpu::Fence fence;
    bool busy = false;
    int width = 0;
    int height = 0;
  };
  std::array<Slot, kSlots> slots_;
};

}  // namespace fluocast::render
