#pragma once
// TurboJPEG encoder (libjpeg-turbo 2.1 tj* API). One instance per thread: the tjhandle is not
// shared, lives in a unique_ptr with tjDestroy as deleter and is freed on every path.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/result.hpp"
#include "stream/image_view.hpp"

namespace fluocast::stream {

enum class Subsampling : std::uint8_t { k444, k422, k420 };

struct EncodeParams {
  int quality = 90;  // 1..100
  Subsampling subsampling = Subsampling::k420;
  bool lossless = false;  // PNG instead of JPEG (quality and subsampling unused); EncoderPool only
};

struct EncodedFrame {
  std::shared_ptr<const std::string> jpeg;  // immutable: fanned out to every client as is (PNG when `png`)
  bool png = false;
  int width = 0;
  int height = 0;
  int quality = 0;
  Subsampling subsampling = Subsampling::k420;
  double encode_ms = 0.0;
};

class JpegEncoder {
 public:
  static core::Result<JpegEncoder> create();

  // Compresses `image` into a new shared payload. Scratch memory is reused between calls; the only
  // per-frame allocation is the payload itself.
  core::Result<EncodedFrame> encode(const ImageView& image, const EncodeParams& params);

 private:
  struct HandleDeleter {
    void operator()(void* handle) const;
  };
  explicit JpegEncoder(std::unique_ptr<void, HandleDeleter> handle) : handle_(std::move(handle)) {}

  std::unique_ptr<void, HandleDeleter> handle_;
  std::vector<unsigned char> scratch_;
};

}  // namespace fluocast::stream
