#pragma once
// Test fixtures: deflates bytes into a zlib or gzip stream, as the files the readers decode
// (gzip NRRD, zlib/gzip zarr chunks) hold them.
#include <zlib.h>

#include <string>

namespace fluocast::io::test {

enum class DeflateWrapper { kZlib, kGzip };

inline std::string deflate_bytes(const std::string& raw, DeflateWrapper wrapper = DeflateWrapper::kGzip,
                                 int level = 6) {
  z_stream z{};
  deflateInit2(&z, level, Z_DEFLATED, wrapper == DeflateWrapper::kGzip ? 16 + MAX_WBITS : MAX_WBITS, 8,
               Z_DEFAULT_STRATEGY);
  std::string out(compressBound(static_cast<uLong>(raw.size())) + 64, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(raw.data()));
  z.avail_in = static_cast<uInt>(raw.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

}  // namespace fluocast::io::test
