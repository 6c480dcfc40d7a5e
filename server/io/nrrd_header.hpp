#pragma once
// The NRRD text header, parsed and checked (sizes, type, encoding, axis roles, spacing).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::io {

inline constexpr std::size_t kMaxNrrdHeaderBytes = 64 * 1024;

struct NrrdHeader {
  core::DataType type = core::DataType::kU8;
  long long size_x = 1, size_y = 1, size_z = 1, channels = 1, timepoints = 1;
  bool channels_interleaved = false;  // a leading channel axis (RGB-color, vector...)
  bool gzip = false;
  bool big_endian = false;
  long long byte_skip = 0;  // -1: data is the last bytes of the file
  std::string data_file;    // detached data, bare file name
  std::array<std::optional<double>, 3> spacing_um;
  std::size_t header_bytes = 0;  // offset of attached data
};

// `text` holds the first bytes of the file (at least the header and its blank line).
core::Result<NrrdHeader> parse_nrrd_header(std::string_view text);

}  // namespace fluocast::io
