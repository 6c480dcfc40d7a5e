#pragma once
// Zarr v2 array metadata (.zarray) and OME-Zarr v0.4 multiscales (.zattrs), parsed from JSON text
// with Boost.JSON into plain structs. Pure functions of the text, so they are fuzzable and
// unit-tested without files. Errors say which key is wrong; they never name a path.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::io {

enum class ZarrCompressor : std::uint8_t { kRaw, kBlosc, kZstd, kGzip, kZlib };
const char* zarr_compressor_name(ZarrCompressor compressor);

struct ZarrArrayMeta {
  std::vector<std::int64_t> shape;   // slowest axis first (C order)
  std::vector<std::int64_t> chunks;  // same rank as shape
  core::DataType type = core::DataType::kU8;
  bool big_endian = false;           // ">u2": bytes are swapped after decoding
  ZarrCompressor compressor = ZarrCompressor::kRaw;
  double fill_value = 0.0;           // what a missing chunk holds (null -> 0)
  char dimension_separator = '.';    // chunk keys "0.1.2" or "0/1/2"

  std::size_t item_bytes() const { return core::bytes_per_voxel(type); }
  std::uint64_t chunk_elements() const;
};

// Parses a .zarray document. Only zarr_format 2, C order, no filters, dtypes u1/u2/f4 (either
// byte order) and the compressors blosc, zstd, gzip, zlib or null are accepted; anything else is
// a clear kUnsupported error, malformed JSON or inconsistent sizes kCorruptData.
core::Result<ZarrArrayMeta> parse_zarray(std::string_view json);

enum class AxisKind : std::uint8_t { kTime, kChannel, kSpace };

struct ZarrAxis {
  std::string name;  // "t", "c", "z", "y", "x" (lower case)
  AxisKind kind = AxisKind::kSpace;
  std::optional<double> um_per_unit;  // space axes with a known unit
};

struct ZarrLevel {
  std::string path;            // relative to the group, validated (no "..", not absolute)
  std::vector<double> scale;   // per axis, dataset and multiscale transforms combined (1 when absent)
};

struct OmeroChannel {
  std::string label;
  std::optional<std::uint32_t> rgb;  // 0xRRGGBB from omero.channels[].color
};

struct OmeMultiscales {
  std::vector<ZarrAxis> axes;
  std::vector<ZarrLevel> levels;  // finest first
  std::vector<OmeroChannel> channels;
  std::string name;
};

// Parses the first multiscale of a .zattrs document (OME-NGFF v0.1-v0.4: axes as objects, as
// names, or absent meaning the last `rank` of t,c,z,y,x). `rank` is the arrays' rank, or 0 when
// not known yet: then absent axes stay empty (and scales empty).
core::Result<OmeMultiscales> parse_ome_multiscales(std::string_view json, int rank);

// Default axes for a plain zarr array of `rank` 2..5 without OME metadata: the last ones of t,c,z,y,x.
core::Result<std::vector<ZarrAxis>> default_axes(int rank);

}  // namespace fluocast::io
