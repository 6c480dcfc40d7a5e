#pragma once
// Float images of ray-cast layers, kept per render key between frames (DESIGN.md "skip what a
// scene doesn't need"): a frame whose layer signature (frame_setup.hpp layer_signature) and
// timepoint equal the cached entry's reuses the image, so 2D-only changes rerun only the 2D
// passes and in composite/layered mode only changed layers are re-cast. Bounded: after each frame,
// least recently used entries of other frames are dropped while the cache holds more than its
// budget (the current frame's images always stay, so memory <= budget + one frame's layers).
// GL thread only.
#include <cstddef>
#include <cstdint>
#include <list>
#include <memory>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "gpu/gl_objects.hpp"
#include "render/frame_setup.hpp"

namespace fluocast::render {

// An RGBA32F image with its framebuffer.
struct FloatTarget {
  int width = 0;
  int height = 0;
  gpu::Texture texture;
  gpu::Framebuffer framebuffer;
  std::size_t bytes() const { return static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 16u; }
};
core::Result<FloatTarget> make_float_target(int width, int height);

class LayerCache {
 public:
  static constexpr int kOverlaySlot = kMaxChannels;  // the overlay pass of SPEC §4
  explicit LayerCache(std::size_t budget_bytes) : budget_bytes_(budget_bytes) {}

  struct Entry {
    std::uint64_t key = 0;
    int slot = 0;
    FloatTarget target;
    bool valid = false;
    FrameSetup signature;
    std::weak_ptr<const core::Timepoint> timepoint;
    std::uint64_t frame = 0;  // last frame that used it
  };
  // The image of (key, slot) at width x height for frame number `frame`; `hit` is true when it
  // already holds the image of `signature` for `timepoint` (no cast needed).
  core::Result<Entry*> acquire(std::uint64_t key, int slot, int width, int height, const FrameSetup& signature,
                               const std::shared_ptr<const core::Timepoint>& timepoint, std::uint64_t frame, bool& hit);
  // After a cast into `entry`: remember what it holds.
  static void fill(Entry& entry, const FrameSetup& signature, const std::shared_ptr<const core::Timepoint>& timepoint);
  // Drops entries of frames before `frame` while over budget, least recently used first.
  void trim(std::uint64_t frame);
  void forget(std::uint64_t key);
  std::size_t bytes() const { return bytes_; }
  std::size_t size() const { return entries_.size(); }

 private:
  std::size_t budget_bytes_;
  std::size_t bytes_ = 0;
  std::list<Entry> entries_;  // stable addresses; a few dozen at most
};

}  // namespace fluocast::render
