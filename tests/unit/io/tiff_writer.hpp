#pragma once
// Test fixtures: writes small TIFFs with libtiff (any layout the readers support) and a
// temporary folder that removes itself. Voxel values come from a function so tests can check
// every voxel after reading.
#include <tiffio.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace fluocast::io::test {

class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() / ("fluocast_io_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

struct TiffSpec {
  int width = 8, height = 6, pages = 4, samples = 1, bits = 16;
  std::uint16_t sample_format = SAMPLEFORMAT_UINT;
  std::uint16_t planar = PLANARCONFIG_CONTIG;
  std::uint16_t compression = COMPRESSION_NONE;
  bool tiled = false;
  bool big_tiff = false;
  int rows_per_strip = 2;
  std::string description;  // first page only
  std::optional<float> x_resolution, y_resolution;
  std::uint16_t resolution_unit = RESUNIT_NONE;
  // After every image page, a reduced-resolution page flagged NewSubfileType=1 (LSM thumbnails).
  bool thumbnails = false;
  std::vector<std::uint8_t> lsm_info;  // CZ_LSMINFO (tag 34412) on the first page when set
  // Pyramidal OME-TIFF: each image page lists this many SubIFDs, level l (1-based) being
  // max(1, width >> l) x max(1, height >> l) with values level_value(page, l, x, y); none on
  // the page numbered sub_ifds_missing_on_page.
  int sub_ifd_levels = 0;
  int sub_ifds_missing_on_page = -1;
  std::function<double(int page, int level, int x, int y)> level_value = [](int p, int l, int x, int y) {
    return (p * 17 + l * 60 + x * 5 + y * 3) % 251;
  };
  std::function<double(int page, int sample, int x, int y)> value = [](int p, int s, int x, int y) {
    return (p * 13 + s * 101 + x * 3 + y * 7) % 251;
  };
};

inline void put_sample(std::vector<std::uint8_t>& buffer, std::size_t index, int bits, std::uint16_t format, double v) {
  if (format == SAMPLEFORMAT_IEEEFP) {
    const float f = static_cast<float>(v);
    std::memcpy(buffer.data() + index * 4, &f, 4);
  } else if (bits == 16) {
    const auto u = static_cast<std::uint16_t>(v);
    std::memcpy(buffer.data() + index * 2, &u, 2);
  } else {
    buffer[index] = static_cast<std::uint8_t>(v);
  }
}

inline void write_page(TIFF* tif, const TiffSpec& s, int page, int width, int height, bool thumbnail, int sub_ifds = 0) {
  TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, static_cast<std::uint32_t>(width));
  TIFFSetField(tif, TIFFTAG_IMAGELENGTH, static_cast<std::uint32_t>(height));
  TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, static_cast<std::uint16_t>(s.samples));
  TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, static_cast<std::uint16_t>(s.bits));
  TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, s.sample_format);
  TIFFSetField(tif, TIFFTAG_PLANARCONFIG, s.planar);
  TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, s.samples == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
  TIFFSetField(tif, TIFFTAG_COMPRESSION, s.compression);
  if (thumbnail) TIFFSetField(tif, TIFFTAG_SUBFILETYPE, static_cast<std::uint32_t>(FILETYPE_REDUCEDIMAGE));
  // libtiff fills the offsets in as it writes the next `sub_ifds` directories.
  std::vector<std::uint64_t> sub_offsets(static_cast<std::size_t>(sub_ifds), 0);
  if (sub_ifds > 0) TIFFSetField(tif, TIFFTAG_SUBIFD, static_cast<std::uint16_t>(sub_ifds), sub_offsets.data());
  if (page == 0 && !thumbnail && !s.description.empty()) TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, s.description.c_str());
  if (s.x_resolution) TIFFSetField(tif, TIFFTAG_XRESOLUTION, *s.x_resolution);
  if (s.y_resolution) TIFFSetField(tif, TIFFTAG_YRESOLUTION, *s.y_resolution);
  if (s.x_resolution || s.y_resolution) TIFFSetField(tif, TIFFTAG_RESOLUTIONUNIT, s.resolution_unit);
  if (page == 0 && !thumbnail && !s.lsm_info.empty()) {
    static const TIFFFieldInfo info[] = {{34412, TIFF_VARIABLE2, TIFF_VARIABLE2, TIFF_BYTE, FIELD_CUSTOM, 1, 1,
                                          const_cast<char*>("CZ_LSMINFO")}};
    TIFFMergeFieldInfo(tif, info, 1);
    TIFFSetField(tif, 34412, static_cast<std::uint32_t>(s.lsm_info.size()), s.lsm_info.data());
  }
  const int bytes = s.bits / 8;
  const bool separate = s.planar == PLANARCONFIG_SEPARATE && s.samples > 1;
  const int chunk_samples = separate ? 1 : s.samples;
  const int planes = separate ? s.samples : 1;
  auto fill = [&](std::vector<std::uint8_t>& buf, int plane, int x0, int y0, int w, int h, int pitch) {
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < chunk_samples; ++c) {
          const int sample = separate ? plane : c;
          const double v = (x0 + x < width && y0 + y < height) ? s.value(page, sample, x0 + x, y0 + y) : 0.0;
          put_sample(buf, (static_cast<std::size_t>(y) * pitch + x) * chunk_samples + c, s.bits, s.sample_format,
                     thumbnail ? 1.0 : v);
        }
  };
  if (s.tiled && !thumbnail) {
    TIFFSetField(tif, TIFFTAG_TILEWIDTH, 16u);
    TIFFSetField(tif, TIFFTAG_TILELENGTH, 16u);
    std::vector<std::uint8_t> tile(16 * 16 * chunk_samples * bytes);
    for (int p = 0; p < planes; ++p)
      for (int y = 0; y < height; y += 16)
        for (int x = 0; x < width; x += 16) {
          std::fill(tile.begin(), tile.end(), 0);
          fill(tile, p, x, y, 16, 16, 16);
          TIFFWriteEncodedTile(tif, TIFFComputeTile(tif, x, y, 0, static_cast<std::uint16_t>(p)), tile.data(),
                               static_cast<tmsize_t>(tile.size()));
        }
  } else {
    const int rps = std::min(s.rows_per_strip, height);
    TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, static_cast<std::uint32_t>(rps));
    const int strips = (height + rps - 1) / rps;
    for (int p = 0; p < planes; ++p)
      for (int i = 0; i < strips; ++i) {
        const int rows = std::min(rps, height - i * rps);
        std::vector<std::uint8_t> strip(static_cast<std::size_t>(rows) * width * chunk_samples * bytes);
        fill(strip, p, 0, i * rps, width, rows, width);
        TIFFWriteEncodedStrip(tif, static_cast<std::uint32_t>(p * strips + i), strip.data(),
                              static_cast<tmsize_t>(strip.size()));
      }
  }
  TIFFWriteDirectory(tif);
}

inline void write_tiff(const std::filesystem::path& path, const TiffSpec& s) {
  TIFF* tif = TIFFOpen(path.c_str(), s.big_tiff ? "w8" : "w");
  ASSERT_NE(tif, nullptr);
  for (int p = 0; p < s.pages; ++p) {
    const int sub_ifds = p == s.sub_ifds_missing_on_page ? 0 : s.sub_ifd_levels;
    write_page(tif, s, p, s.width, s.height, false, sub_ifds);
    for (int l = 1; l <= sub_ifds; ++l) {
      TiffSpec level = s;
      level.description.clear();
      level.lsm_info.clear();
      level.value = [&s, l](int page, int, int x, int y) { return s.level_value(page, l, x, y); };
      write_page(tif, level, p, std::max(1, s.width >> l), std::max(1, s.height >> l), false);
    }
    if (s.thumbnails) write_page(tif, s, p, std::max(1, s.width / 2), std::max(1, s.height / 2), true);
  }
  TIFFClose(tif);
}

inline void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace fluocast::io::test
