#include "stream/png_encoder.hpp"

#include <png.h>

#include <cstring>
#include <vector>

namespace fluocast::stream {

core::Result<std::string> encode_png(const ImageView& image, bool opaque) {
  if (image.width <= 0 || image.height <= 0 || image.rgba.size() != image.expected_bytes()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "image buffer does not match its size");
  }
  const std::uint8_t* pixels = image.rgba.data();
  std::vector<std::uint8_t> rgb;
  png_uint_32 format = PNG_FORMAT_RGBA;
  int row_bytes = image.width * 4;
  if (opaque) {
    // libpng's simplified API would composite RGBA over a background; drop alpha ourselves.
    rgb.resize(static_cast<std::size_t>(image.width) * image.height * 3);
    for (std::size_t i = 0, n = static_cast<std::size_t>(image.width) * image.height; i < n; ++i) {
      std::memcpy(&rgb[i * 3], &pixels[i * 4], 3);
    }
    pixels = rgb.data();
    format = PNG_FORMAT_RGB;
    row_bytes = image.width * 3;
  }
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = format;
  const png_int_32 stride = image.bottom_up ? -row_bytes : row_bytes;  // negative: start at the last row
  png_alloc_size_t size = 0;
  if (png_image_write_to_memory(&png, nullptr, &size, 0, pixels, stride, nullptr) == 0) {
    std::string message = std::string("PNG encoding failed: ") + png.message;
    png_image_free(&png);
    return core::make_error(core::ErrorCode::kInternal, message);
  }
  std::string out(size, '\0');
  if (png_image_write_to_memory(&png, out.data(), &size, 0, pixels, stride, nullptr) == 0) {
    std::string message = std::string("PNG encoding failed: ") + png.message;
    png_image_free(&png);
    return core::make_error(core::ErrorCode::kInternal, message);
  }
  out.resize(size);
  return out;
}

}  // namespace fluocast::stream
