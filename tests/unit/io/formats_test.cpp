// NRRD, Olympus OIF/OIB, folders (sections, time series) and bad input of every kind.
#include <gtest/gtest.h>

#include "deflate_bytes.hpp"
#include "io/nrrd_header.hpp"
#include "io/open_dataset.hpp"
#include "olympus_writer.hpp"
#include "tiff_writer.hpp"

namespace fluocast::io {
namespace {

using test::TempDir;
using test::TiffSpec;
using test::write_tiff;

std::string gzip(const std::string& raw) { return test::deflate_bytes(raw); }

// 4x3x2 u16 values v = x + 10y + 100z (+1000 per channel / timepoint block).
std::string u16_block(int blocks, bool big_endian) {
  std::string raw;
  for (int b = 0; b < blocks; ++b)
    for (int z = 0; z < 2; ++z)
      for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 4; ++x) {
          const auto v = static_cast<std::uint16_t>(b * 1000 + x + 10 * y + 100 * z);
          raw += big_endian ? static_cast<char>(v >> 8) : static_cast<char>(v & 255);
          raw += big_endian ? static_cast<char>(v & 255) : static_cast<char>(v >> 8);
        }
  return raw;
}

TEST(Nrrd, RawGzipEndianAndTime) {
  TempDir dir;
  const std::string header = "NRRD0004\n# comment\ntype: unsigned short\ndimension: 4\nsizes: 4 3 2 2\n"
                             "kinds: domain domain domain time\nspacings: 0.5 0.5 2 NaN\n";
  test::write_bytes(dir / "raw.nrrd", header + "encoding: raw\nendian: little\n\n" + u16_block(2, false));
  test::write_bytes(dir / "gz.nrrd", header + "encoding: gzip\nendian: big\n\n" + gzip(u16_block(2, true)));
  for (const char* name : {"raw.nrrd", "gz.nrrd"}) {
    auto d = open_dataset((dir / name).string());
    ASSERT_TRUE(d.ok()) << d.error().message;
    const auto& info = d.value()->info();
    EXPECT_EQ(info.format, "nrrd");
    EXPECT_EQ(info.dims, glm::ivec3(4, 3, 2));
    EXPECT_EQ(info.timepoint_count, 2);
    EXPECT_EQ(info.voxel_size_um, glm::dvec3(0.5, 0.5, 2.0));
    EXPECT_TRUE(info.voxel_size_from_file);
    auto tp = d.value()->timepoint(1);
    ASSERT_TRUE(tp.ok()) << tp.error().message;
    EXPECT_EQ(tp.value()->channels[0]->raw(3, 2, 1), 1000 + 3 + 20 + 100) << name;
  }
}

TEST(Nrrd, InterleavedChannelsAndSpaceDirections) {
  TempDir dir;
  std::string raw;
  for (int i = 0; i < 4 * 3 * 2; ++i) raw += {static_cast<char>(i), static_cast<char>(200 - i)};
  test::write_bytes(dir / "rgb.nrrd", "NRRD0005\ntype: uint8\ndimension: 4\nsizes: 2 4 3 2\nkinds: vector domain domain domain\n"
                                      "space dimension: 3\nspace directions: none (0.001,0,0) (0,0.001,0) (0,0,0.003)\n"
                                      "space units: \"mm\" \"mm\" \"mm\"\nencoding: raw\n\n" + raw);
  auto d = open_dataset((dir / "rgb.nrrd").string());
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_EQ(d.value()->info().channel_count, 2);
  EXPECT_NEAR(d.value()->info().voxel_size_um.x, 1.0, 1e-9);
  EXPECT_NEAR(d.value()->info().voxel_size_um.z, 3.0, 1e-9);
  auto tp = d.value()->timepoint(0);
  ASSERT_TRUE(tp.ok());
  EXPECT_EQ(tp.value()->channels[0]->raw(1, 0, 0), 1);
  EXPECT_EQ(tp.value()->channels[1]->raw(1, 0, 0), 199);
}

TEST(Nrrd, TruncatedAndAbsurdHeadersFailCleanly) {
  TempDir dir;
  test::write_bytes(dir / "short.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n\n" + std::string(10, 'x'));
  auto s = open_dataset((dir / "short.nrrd").string());
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, core::ErrorCode::kCorruptData);
  EXPECT_NE(s.error().message.find("short.nrrd: the data is truncated"), std::string::npos) << s.error().message;

  test::write_bytes(dir / "huge.nrrd", "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 100000 100000 100000\nencoding: raw\n\n");
  auto h = open_dataset((dir / "huge.nrrd").string());
  ASSERT_FALSE(h.ok());
  EXPECT_EQ(h.error().code, core::ErrorCode::kResourceExhausted);  // refused before allocating
  test::write_bytes(dir / "long.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4294967296 1 1\nencoding: raw\n\n");
  auto l = open_dataset((dir / "long.nrrd").string());
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.error().code, core::ErrorCode::kResourceExhausted);  // 4 GiB fits the byte cap but not an int axis

  test::write_bytes(dir / "gzcut.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 64 64 64\nencoding: gzip\n\n" +
                                         gzip(std::string(64 * 64 * 64, 'a')).substr(0, 40));
  auto g = open_dataset((dir / "gzcut.nrrd").string());
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.error().code, core::ErrorCode::kCorruptData);

  EXPECT_FALSE(parse_nrrd_header("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4\n\n").ok());
  EXPECT_FALSE(parse_nrrd_header("NRRD0004\ntype: int64\ndimension: 3\nsizes: 4 4 4\n\n").ok());
  EXPECT_FALSE(parse_nrrd_header("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\n").ok());  // no blank line
  EXPECT_FALSE(parse_nrrd_header("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 -4 4\n\n").ok());
}

// ---- Olympus OIF ----
using test::oif_text;
using test::utf16le;

TEST(Oif, IniFolderAndCalibration) {
  TempDir dir;
  test::write_bytes(dir / "cell.oif", oif_text(2, 3, 2));
  std::filesystem::create_directories(dir / "cell.oif.files");
  for (int c = 1; c <= 2; ++c)
    for (int z = 1; z <= 3; ++z)
      for (int t = 1; t <= 2; ++t) {
        TiffSpec s;
        s.pages = 1;
        s.value = [=](int, int, int x, int y) { return c * 1000 + z * 100 + t * 10 + x + y; };
        char name[64];
        std::snprintf(name, sizeof name, "s_C%03dZ%03dT%03d.tif", c, z, t);
        write_tiff(dir / "cell.oif.files" / name, s);
      }
  test::write_bytes(dir / "cell.oif.files" / "s_C001.pty", "junk");
  auto d = open_dataset((dir / "cell.oif").string());
  ASSERT_TRUE(d.ok()) << d.error().message;
  const auto& info = d.value()->info();
  EXPECT_EQ(info.format, "oif");
  EXPECT_EQ(info.dims, glm::ivec3(8, 6, 3));
  EXPECT_EQ(info.channel_count, 2);
  EXPECT_EQ(info.timepoint_count, 2);
  EXPECT_NEAR(info.voxel_size_um.x, 0.3, 1e-12);
  EXPECT_NEAR(info.voxel_size_um.z, 1.0, 1e-12);  // 2000 nm over 2 steps
  EXPECT_DOUBLE_EQ(info.time_interval_s, 0.5);
  EXPECT_EQ(info.significant_bits, 12);
  EXPECT_EQ(info.channels[0].name, "CH1");
  EXPECT_DOUBLE_EQ(*info.channels[0].emission_nm, 520.0);
  EXPECT_FALSE(info.channels[1].emission_nm.has_value());
  EXPECT_EQ(info.channels[1].color, glm::vec3(1, 0, 1));  // 633 nm: far red shown as magenta
  auto tp = d.value()->timepoint(1);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  EXPECT_EQ(tp.value()->channels[1]->raw(2, 1, 2), 2000 + 300 + 20 + 3);

  std::filesystem::remove(dir / "cell.oif.files" / "s_C002Z002T002.tif");
  auto missing = open_dataset((dir / "cell.oif").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("C002Z002T002"), std::string::npos) << missing.error().message;
}

// ---- Olympus OIB, built at test time with the OLE2 writer ----
// 2 channels, 2 slices, 2 timepoints of `size` x `size` pixels: 8x8 planes land in the mini
// stream, 48x48 in regular sectors.
std::string make_oib(const TempDir& dir, int size, bool drop_one_plane = false) {
  return test::make_oib(dir.path(), {size, size, 2}, 2, 2,
                        [](int c, int z, int t, int x, int y) { return (c + 1) * 1000 + (z + 1) * 100 + (t + 1) * 10 + (x + y) % 10; },
                        drop_one_plane ? glm::ivec3(1, 1, 0) : glm::ivec3(-1));
}

TEST(Oib, GeneratedCompoundFilesSmallAndLargeStreams) {
  TempDir dir;
  for (int size : {8, 48}) {
    test::write_bytes(dir / "cell.oib", make_oib(dir, size));
    auto d = open_dataset((dir / "cell.oib").string());
    ASSERT_TRUE(d.ok()) << d.error().message;
    const auto& info = d.value()->info();
    EXPECT_EQ(info.format, "oib");
    EXPECT_EQ(info.dims, glm::ivec3(size, size, 2));
    EXPECT_EQ(info.channel_count, 2);
    EXPECT_EQ(info.timepoint_count, 2);
    EXPECT_NEAR(info.voxel_size_um.z, 2.0, 1e-12);  // 2000 nm over one step
    EXPECT_EQ(info.channels[1].name, "CH2");
    auto tp = d.value()->timepoint(1);
    ASSERT_TRUE(tp.ok()) << tp.error().message;
    EXPECT_EQ(tp.value()->channels[1]->raw(3, 4, 1), 2000 + 200 + 20 + 7);
  }
}

TEST(Oib, CorruptCompoundFilesFailCleanly) {
  TempDir dir;
  const std::string good = make_oib(dir, 48);
  auto expect_error = [&](const std::string& bytes, const char* what) {
    test::write_bytes(dir / "bad.oib", bytes);
    auto d = open_dataset((dir / "bad.oib").string());
    ASSERT_FALSE(d.ok()) << what;
    EXPECT_NE(d.error().message.find("bad.oib"), std::string::npos) << what << ": " << d.error().message;
  };
  for (double f : {0.1, 0.5, 0.9}) expect_error(good.substr(0, static_cast<std::size_t>(good.size() * f)), "truncated");
  std::string wild_dir = good;
  const std::uint32_t outside = 0x00FFFFFF;
  std::memcpy(wild_dir.data() + 0x30, &outside, 4);
  expect_error(wild_dir, "directory outside the file");
  std::string many_fat = good;
  const std::uint32_t huge = 0x7FFFFFFF;
  std::memcpy(many_fat.data() + 0x2C, &huge, 4);
  expect_error(many_fat, "absurd FAT sector count");
  // A FAT chain that loops: the first data sector points at itself.
  std::string loop = good;
  std::uint32_t fat_sector = 0;
  std::memcpy(&fat_sector, good.data() + 0x4C, 4);
  const std::uint32_t self = 0;
  std::memcpy(loop.data() + 512 + fat_sector * 512, &self, 4);
  expect_error(loop, "looping chain");
  expect_error(make_oib(dir, 48, /*drop_one_plane=*/true), "missing plane");
}

// ---- folders ----
TEST(Folder, NumberedSectionsInNaturalOrder) {
  TempDir dir;
  for (int z = 1; z <= 12; ++z) {
    TiffSpec s;
    s.pages = 1;
    s.value = [z](int, int, int x, int) { return z * 10 + x; };
    write_tiff(dir / ("section" + std::to_string(z) + ".tif"), s);
  }
  test::write_bytes(dir / "notes.txt", "not an image");
  auto d = open_dataset(dir.path().string());
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_EQ(d.value()->info().format, "tiff-sequence");
  EXPECT_EQ(d.value()->info().dims.z, 12);
  auto tp = d.value()->timepoint(0);
  ASSERT_TRUE(tp.ok());
  for (int z = 0; z < 12; ++z) EXPECT_EQ(tp.value()->channels[0]->raw(1, 0, z), (z + 1) * 10 + 1);
}

TEST(Folder, TimeSeriesByUnderscoreTAndMismatchedFile) {
  TempDir dir;
  for (int t : {1, 2, 10}) {
    TiffSpec s;
    s.pages = 3;
    s.value = [t](int p, int, int x, int) { return t * 100 + p * 10 + x; };
    write_tiff(dir / ("embryo_T" + std::to_string(t) + "_ch0.tif"), s);
  }
  auto d = open_dataset(dir.path().string());
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_EQ(d.value()->info().timepoint_count, 3);
  EXPECT_EQ(d.value()->info().dims.z, 3);
  auto last = d.value()->timepoint(2);
  ASSERT_TRUE(last.ok()) << last.error().message;
  EXPECT_EQ(last.value()->index, 2);
  EXPECT_EQ(last.value()->channels[0]->raw(4, 0, 2), 1000 + 20 + 4);  // T10 sorts after T2

  TiffSpec other;
  other.pages = 2;  // a different depth
  write_tiff(dir / "embryo_T2_ch0.tif", other);
  auto bad = d.value()->timepoint(1);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("embryo_T2_ch0.tif"), std::string::npos);
  EXPECT_TRUE(d.value()->timepoint(2).ok());  // other timepoints unaffected
}

TEST(Folder, LeadingTNumbers) {
  TempDir dir;
  for (int t : {0, 1}) {
    TiffSpec s;
    s.value = [t](int, int, int, int) { return t + 5; };
    write_tiff(dir / ("t" + std::to_string(t) + ".tif"), s);
  }
  auto d = open_dataset(dir.path().string());
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_EQ(d.value()->info().timepoint_count, 2);
  EXPECT_EQ(d.value()->timepoint(1).value()->channels[0]->raw(0, 0, 0), 6);
}

// ---- bad input ----
TEST(BadInput, TruncatedCorruptEmptyAndMissingFiles) {
  TempDir dir;
  TiffSpec s;
  s.width = 64;
  s.height = 64;
  s.pages = 4;
  write_tiff(dir / "whole.tif", s);
  const std::string bytes = test::read_bytes(dir / "whole.tif");
  // Cut inside the pixel data, and cut inside the IFD chain.
  test::write_bytes(dir / "cut_data.tif", bytes.substr(0, bytes.size() / 3));
  test::write_bytes(dir / "cut_head.tif", bytes.substr(0, 6));
  test::write_bytes(dir / "junk.tif", std::string("II*\0", 4) + std::string(200, '\x7f'));
  test::write_bytes(dir / "empty.tif", "");
  test::write_bytes(dir / "ole.oib", std::string("\xD0\xCF\x11\xE0\xA1\xB1\x1A\xE1", 8) + std::string(600, '\0'));
  test::write_bytes(dir / "text.oif", "hello");
  for (const char* name : {"cut_data.tif", "cut_head.tif", "junk.tif", "empty.tif", "ole.oib", "text.oif", "none.tif"}) {
    auto d = open_dataset((dir / name).string());
    ASSERT_FALSE(d.ok()) << name;
    EXPECT_NE(d.error().message.find(name), std::string::npos) << d.error().message;
    EXPECT_EQ(d.error().message.find(dir.path().string()), std::string::npos) << "leaks the folder: " << d.error().message;
  }
  EXPECT_EQ(open_dataset((dir / "none.tif").string()).error().code, core::ErrorCode::kNotFound);
}

TEST(BadInput, AbsurdDeclaredSizesAreRefusedBeforeAllocating) {
  TempDir dir;
  TiffSpec s;
  s.pages = 1;
  s.description = "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><Image><Pixels DimensionOrder=\"XYZCT\" "
                  "Type=\"uint16\" SizeX=\"8\" SizeY=\"6\" SizeZ=\"2000000000\" SizeC=\"1\" SizeT=\"1\"><TiffData/></Pixels></Image></OME>";
  write_tiff(dir / "huge.ome.tif", s);
  auto d = open_dataset((dir / "huge.ome.tif").string());
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.error().code, core::ErrorCode::kResourceExhausted);

  TiffSpec big;
  big.width = 256;
  big.height = 256;
  big.pages = 4;
  write_tiff(dir / "limit.tif", big);
  OpenOptions small;
  small.max_volume_bytes = 100 * 1024;  // --max-volume-mb cap
  auto capped = open_dataset((dir / "limit.tif").string(), small);
  ASSERT_FALSE(capped.ok());
  EXPECT_EQ(capped.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(capped.error().message.find("limit.tif"), std::string::npos);
}

}  // namespace
}  // namespace fluocast::io
