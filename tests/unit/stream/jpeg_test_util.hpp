#pragma once
// Test helpers: a procedural RGBA image and a TurboJPEG decoder to check what the encoder wrote.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <turbojpeg.h>

namespace fluocast::stream::test {

inline std::vector<std::uint8_t> gradient_rgba(int w, int h) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * 4);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      auto* p = &px[(static_cast<std::size_t>(y) * w + x) * 4];
      p[0] = static_cast<std::uint8_t>(255 * x / std::max(1, w - 1));
      p[1] = static_cast<std::uint8_t>(255 * y / std::max(1, h - 1));
      p[2] = 128;
      p[3] = 255;
    }
  }
  return px;
}

struct Decoded {
  int width = 0;
  int height = 0;
  int subsampling = -1;
  std::vector<std::uint8_t> rgba;  // top-down
};

inline bool decode_jpeg(const std::string& jpeg, Decoded& out) {
  tjhandle h = tjInitDecompress();
  if (h == nullptr) return false;
  int w = 0, ht = 0, sub = 0, cs = 0;
  auto* src = reinterpret_cast<const unsigned char*>(jpeg.data());
  bool ok = tjDecompressHeader3(h, src, jpeg.size(), &w, &ht, &sub, &cs) == 0;
  if (ok) {
    out.width = w;
    out.height = ht;
    out.subsampling = sub;
    out.rgba.assign(static_cast<std::size_t>(w) * ht * 4, 0);
    ok = tjDecompress2(h, src, jpeg.size(), out.rgba.data(), w, w * 4, ht, TJPF_RGBA, 0) == 0;
  }
  tjDestroy(h);
  return ok;
}

inline double psnr_rgb(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  double se = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) {
    if (i % 4 == 3) continue;
    const double d = double(a[i]) - double(b[i]);
    se += d * d;
    ++n;
  }
  const double mse = se / double(std::max<std::size_t>(n, 1));
  return mse == 0.0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 / mse);
}

}  // namespace fluocast::stream::test
