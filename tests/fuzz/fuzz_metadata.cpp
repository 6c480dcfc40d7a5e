// libFuzzer target for the text/binary metadata parsers; the first byte picks the parser.
#include <cstdint>
#include <span>
#include <string_view>
#include <memory>

#include "io/imagej_metadata.hpp"
#include "io/ini_file.hpp"
#include "io/lsm_metadata.hpp"
#include "io/nrrd_header.hpp"
#include "io/ome_metadata.hpp"
#include "io/zarr_array.hpp"
#include "io/zarr_metadata.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(data) + 1, size - 1);
  switch (data[0] % 9) {
    case 0: (void)fluocast::io::parse_imagej_description(text); break;
    case 1: (void)fluocast::io::parse_ome_xml(text); break;
    case 2: (void)fluocast::io::parse_nrrd_header(text); break;
    case 3: (void)fluocast::io::IniFile::parse(bytes); break;
    case 4: (void)fluocast::io::parse_lsm_info(bytes); break;
    case 5: (void)fluocast::io::parse_lsm_channel_block(bytes); break;
    case 6: (void)fluocast::io::parse_zarray(text); break;
    case 7: (void)fluocast::io::parse_ome_multiscales(text, data[0] / 9 % 6); break;  // rank 0 (unknown) to 5
    default: {
      // Zarr chunk decoders: two more bytes pick the codec and the declared chunk size (1 B to
      // 64 KiB, allocated exactly, so a decoder writing past it shows up under ASan).
      if (bytes.size() < 2) break;
      const auto compressor = static_cast<fluocast::io::ZarrCompressor>(static_cast<unsigned>(bytes[0]) % 5);
      const std::size_t out_size = std::size_t{1} << (static_cast<unsigned>(bytes[1]) % 17);
      const auto out = std::make_unique<std::byte[]>(out_size);
      (void)fluocast::io::decode_zarr_chunk(compressor, bytes.subspan(2), std::span<std::byte>(out.get(), out_size));
      break;
    }
  }
  return 0;
}
