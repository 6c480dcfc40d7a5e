#pragma once
// Writing rendered images to disk for the batch commands (libpng's simplified API). Rows are
// written top-down; pass bottom_up for GL readback order.
#include <cstdint>
#include <span>
#include <string>

#include "core/result.hpp"

namespace fluocast::render {

core::Status write_png_rgba8(const std::string& path, int width, int height, std::span<const std::uint8_t> rgba,
                             bool bottom_up);
// One 16-bit grey channel (raw values, e.g. a maximum projection for a figure).
core::Status write_png_gray16(const std::string& path, int width, int height, std::span<const std::uint16_t> values,
                              bool bottom_up);

}  // namespace fluocast::render
