#include "render/image_file.hpp"

#include <png.h>

#include <cstring>
#include <vector>

namespace fluocast::render {

namespace {

core::Status write(const std::string& path, int width, int height, const void* pixels, png_uint_32 format, int row_bytes,
                   bool bottom_up) {
  if (width <= 0 || height <= 0) return core::make_error(core::ErrorCode::kInvalidArgument, "image has no pixels");
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  image.width = static_cast<png_uint_32>(width);
  image.height = static_cast<png_uint_32>(height);
  image.format = format;
  // A negative stride makes libpng start from the last row: bottom-up buffers come out upright.
  const png_int_32 stride = bottom_up ? -row_bytes : row_bytes;
  if (png_image_write_to_file(&image, path.c_str(), 0, pixels, stride, nullptr) == 0) {
    std::string message = "cannot write PNG " + path + ": " + image.message;
    png_image_free(&image);
    return core::make_error(core::ErrorCode::kIo, message);
  }
  return {};
}

}  // namespace

core::Status write_png_rgba8(const std::string& path, int width, int height, std::span<const std::uint8_t> rgba,
                             bool bottom_up) {
  if (rgba.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 4u) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "RGBA buffer does not match the image size");
  }
  return write(path, width, height, rgba.data(), PNG_FORMAT_RGBA, width * 4, bottom_up);
}

core::Status write_png_gray16(const std::string& path, int width, int height, std::span<const std::uint16_t> values,
                              bool bottom_up) {
  if (values.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "value buffer does not match the image size");
  }
  // PNG_FORMAT_LINEAR_Y: 16-bit grey stored as is (no gamma encoding of the raw values).
  return write(path, width, height, values.data(), PNG_FORMAT_LINEAR_Y, width, bottom_up);
}

}  // namespace fluocast::render
