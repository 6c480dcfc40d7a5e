// libFuzzer target for the text/binary metadata parsers; the first byte picks the parser.
#include <cstdint>
#include <span>
#include <string_view>

#include "io/imagej_metadata.hpp"
#include "io/ini_file.hpp"
#include "io/lsm_metadata.hpp"
#include "io/nrrd_header.hpp"
#include "io/ome_metadata.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(data) + 1, size - 1);
  switch (data[0] % 6) {
    case 0: (void)fluocast::io::parse_imagej_description(text); break;
    case 1: (void)fluocast::io::parse_ome_xml(text); break;
    case 2: (void)fluocast::io::parse_nrrd_header(text); break;
    case 3: (void)fluocast::io::IniFile::parse(bytes); break;
    case 4: (void)fluocast::io::parse_lsm_info(bytes); break;
    default: (void)fluocast::io::parse_lsm_channel_block(bytes); break;
  }
  return 0;
}
