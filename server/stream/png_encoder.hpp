#pragma once
// Lossless stills: RGBA8 -> PNG in memory (libpng's simplified API). Rows come out top-down;
// bottom-up views (GL readback) are flipped by the encoder, not copied.
#include <cstdint>
#include <string>

#include "core/result.hpp"
#include "stream/image_view.hpp"

namespace fluocast::stream {

// The whole PNG file. `opaque`: write RGB (alpha dropped), which is what a rendered view is.
core::Result<std::string> encode_png(const ImageView& image, bool opaque = true);

}  // namespace fluocast::stream
