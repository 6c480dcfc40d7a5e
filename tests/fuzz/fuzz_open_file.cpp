// libFuzzer target: any bytes as a file handed to open_dataset() (TIFF, ImageJ, OME-TIFF, LSM,
// OIB, NRRD by signature), then every timepoint read. Limits keep allocations small so the
// fuzzer looks for crashes and leaks, not for out-of-memory.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "io/open_dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("fluocast_fuzz_" + std::to_string(::getpid()) + ".bin");
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  fluocast::io::OpenOptions options;
  options.max_volume_bytes = 16 << 20;
  options.max_timepoints = 8;
  options.max_channels = 8;
  auto dataset = fluocast::io::open_dataset(path.string(), options);
  if (dataset) {
    for (int t = 0; t < dataset.value()->info().timepoint_count; ++t) (void)dataset.value()->timepoint(t);
  }
  return 0;
}
