#include "stream/jpeg_encoder.hpp"

#include <chrono>
#include <limits>

#include <turbojpeg.h>

namespace fluocast::stream {
namespace {

int to_tj_subsampling(Subsampling s) {
  switch (s) {
    case Subsampling::k444: return TJSAMP_444;
    case Subsampling::k422: return TJSAMP_422;
    case Subsampling::k420: return TJSAMP_420;
  }
  return TJSAMP_420;
}

constexpr int kMaxDimension = 16384;

}  // namespace

void JpegEncoder::HandleDeleter::operator()(void* handle) const {
  if (handle != nullptr) tjDestroy(static_cast<tjhandle>(handle));
}

core::Result<JpegEncoder> JpegEncoder::create() {
  tjhandle handle = tjInitCompress();
  if (handle == nullptr) {
    return core::make_error(core::ErrorCode::kInternal, "cannot create a JPEG compressor");
  }
  return JpegEncoder(std::unique_ptr<void, HandleDeleter>(handle));
}

core::Result<EncodedFrame> JpegEncoder::encode(const ImageView& image, const EncodeParams& params) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  if (image.width <= 0 || image.height <= 0 || image.width > kMaxDimension || image.height > kMaxDimension) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "image size out of range");
  }
  if (image.rgba.size() < image.expected_bytes()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "image buffer smaller than width*height*4");
  }
  if (params.quality < 1 || params.quality > 100) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "JPEG quality must be in 1..100");
  }
  const int subsamp = to_tj_subsampling(params.subsampling);
  const unsigned long capacity = tjBufSize(image.width, image.height, subsamp);
  if (capacity == static_cast<unsigned long>(-1)) {
    return core::make_error(core::ErrorCode::kInternal, "cannot size the JPEG buffer");
  }
  if (scratch_.size() < capacity) scratch_.resize(capacity);

  unsigned char* out = scratch_.data();
  unsigned long out_size = capacity;
  int flags = TJFLAG_NOREALLOC;
  if (image.bottom_up) flags |= TJFLAG_BOTTOMUP;
  // tjCompress2 takes a non-const source pointer but never writes to it.
  const int rc = tjCompress2(static_cast<tjhandle>(handle_.get()), const_cast<unsigned char*>(image.rgba.data()),
                             image.width, image.width * 4, image.height, TJPF_RGBA, &out, &out_size, subsamp,
                             params.quality, flags);
  if (rc != 0) {
    return core::make_error(core::ErrorCode::kInternal,
                            std::string("JPEG encode failed: ") + tjGetErrorStr2(static_cast<tjhandle>(handle_.get())));
  }
  EncodedFrame frame;
  frame.jpeg = std::make_shared<const std::string>(reinterpret_cast<const char*>(out), out_size);
  frame.width = image.width;
  frame.height = image.height;
  frame.quality = params.quality;
  frame.subsampling = params.subsampling;
  frame.encode_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return frame;
}

}  // namespace fluocast::stream
