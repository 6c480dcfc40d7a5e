#pragma once
// A plain, non-owning view of an RGBA8 image: what the encoder reads. stream/ does not depend on
// render/; session/ adapts render::RenderedImage to this view and keeps the pixels alive.
#include <cstddef>
#include <cstdint>
#include <span>

namespace fluocast::stream {

struct ImageView {
  int width = 0;
  int height = 0;
  bool bottom_up = false;               // rows stored bottom-up (GL readback order)
  std::span<const std::uint8_t> rgba;   // tightly packed, width * height * 4 bytes

  std::size_t expected_bytes() const {
    return static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 4u;
  }
};

}  // namespace fluocast::stream
