#pragma once
// Decoding of the images integration tests receive (JPEG frames, PNG frames and stills) to RGB
// rows from the top, and simple comparisons. Header-only: a test using it links PNG::PNG and
// libturbojpeg.
#include <png.h>
#include <turbojpeg.h>

#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "fluocast/v1/fluocast.pb.h"

namespace fluocast::test {

struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> px;  // RGB, rows from the top
};

inline RgbImage decode_jpeg_rgb(const std::string& jpeg) {
  RgbImage out;
  tjhandle handle = tjInitDecompress();
  int subsampling = 0;
  int colorspace = 0;
  auto* data = reinterpret_cast<const unsigned char*>(jpeg.data());
  if (tjDecompressHeader3(handle, data, static_cast<unsigned long>(jpeg.size()), &out.width, &out.height, &subsampling,
                          &colorspace) == 0) {
    out.px.resize(static_cast<std::size_t>(out.width) * out.height * 3);
    if (tjDecompress2(handle, data, static_cast<unsigned long>(jpeg.size()), out.px.data(), out.width, 0, out.height,
                      TJPF_RGB, 0) != 0) {
      out = {};
    }
  }
  tjDestroy(handle);
  return out;
}

inline RgbImage decode_png_rgb(const std::string& png) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  RgbImage out;
  if (png_image_begin_read_from_memory(&image, png.data(), png.size()) == 0) return out;
  image.format = PNG_FORMAT_RGB;
  out.width = static_cast<int>(image.width);
  out.height = static_cast<int>(image.height);
  out.px.resize(PNG_IMAGE_SIZE(image));
  if (png_image_finish_read(&image, nullptr, out.px.data(), 0, nullptr) == 0) return {};
  return out;
}

// A streamed frame's picture (JPEG, or PNG for lossless stills).
inline RgbImage decode_frame_rgb(const fluocast::v1::Frame& frame) {
  return frame.codec() == fluocast::v1::FRAME_CODEC_PNG ? decode_png_rgb(frame.jpeg()) : decode_jpeg_rgb(frame.jpeg());
}

inline int pixel_distance(const RgbImage& a, const RgbImage& b, std::size_t pixel) {
  const std::size_t i = pixel * 3;
  return std::abs(a.px[i] - b.px[i]) + std::abs(a.px[i + 1] - b.px[i + 1]) + std::abs(a.px[i + 2] - b.px[i + 2]);
}

// Pixels where a and b differ clearly (JPEG noise stays well below the default).
inline std::vector<std::size_t> changed_pixels(const RgbImage& a, const RgbImage& b, int threshold = 48) {
  std::vector<std::size_t> out;
  if (a.px.size() != b.px.size()) return out;
  for (std::size_t p = 0; p < a.px.size() / 3; ++p) {
    if (pixel_distance(a, b, p) > threshold) out.push_back(p);
  }
  return out;
}

// Mean summed RGB distance over `pixels` (huge when the sizes differ or there are none).
inline double mean_distance(const RgbImage& a, const RgbImage& b, const std::vector<std::size_t>& pixels) {
  if (pixels.empty() || a.px.size() != b.px.size()) return 1e9;
  double sum = 0.0;
  for (std::size_t p : pixels) sum += pixel_distance(a, b, p);
  return sum / static_cast<double>(pixels.size());
}

}  // namespace fluocast::test
