// io::write_tiff / write_tiff_labels: round trips through fluocast's own reader (values and voxel
// size exact), the on-disk layout libtiff sees (ImageJ description, Deflate, 32-bit labels), atomic
// replacement and clear errors that leave nothing behind.
#include <gtest/gtest.h>
#include <tiffio.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "io/open_dataset.hpp"
#include "io/tiff_writer.hpp"

namespace fluocast::io {
namespace {

namespace fs = std::filesystem;

class ScratchDir {
 public:
  ScratchDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() / ("fluocast_tiffw_" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path operator/(const std::string& name) const { return path_ / name; }
  // Names in the folder (temporary files included, they are hidden dot-files).
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(path_)) names.push_back(e.path().filename().string());
    return names;
  }

 private:
  fs::path path_;
};

// A volume whose every voxel differs from its neighbours (catches swapped axes and page order).
core::Volume patterned(glm::ivec3 dims, core::DataType type, glm::dvec3 spacing) {
  core::Volume v(dims, type, spacing);
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        const std::size_t i = v.index(x, y, z);
        const unsigned n = static_cast<unsigned>(x * 7 + y * 131 + z * 1031);
        if (type == core::DataType::kU8) v.as<std::uint8_t>()[i] = static_cast<std::uint8_t>(n % 251);
        if (type == core::DataType::kU16) v.as<std::uint16_t>()[i] = static_cast<std::uint16_t>((n * 37) % 65521);
        if (type == core::DataType::kF32) v.as<float>()[i] = static_cast<float>(n) * 0.37f - 100.25f;
      }
  return v;
}

std::shared_ptr<const core::Volume> read_back(const fs::path& path, core::DatasetInfo* info = nullptr) {
  auto d = open_dataset(path.string());
  EXPECT_TRUE(d.ok()) << (d.ok() ? "" : d.error().message);
  if (!d.ok()) return nullptr;
  if (info) *info = d.value()->info();
  auto tp = d.value()->timepoint(0);
  EXPECT_TRUE(tp.ok()) << (tp.ok() ? "" : tp.error().message);
  if (!tp.ok()) return nullptr;
  return tp.value()->channels.at(0);
}

struct TypeCase {
  core::DataType type;
  glm::ivec3 dims;
};

class WriteTiffRoundTrip : public ::testing::TestWithParam<TypeCase> {};

TEST_P(WriteTiffRoundTrip, ValuesAndVoxelSizeExact) {
  const TypeCase c = GetParam();
  ScratchDir dir;
  const glm::dvec3 spacing{0.25, 0.5, 1.7};  // 1/x and 1/y are floats; z is text with 17 digits
  const core::Volume original = patterned(c.dims, c.type, spacing);
  const fs::path path = dir / "stack.tif";
  auto written = write_tiff(path, original);
  ASSERT_TRUE(written.ok()) << written.error().message;

  core::DatasetInfo info;
  auto back = read_back(path, &info);
  ASSERT_TRUE(back);
  EXPECT_EQ(info.format, "imagej");
  EXPECT_EQ(info.dims, c.dims);
  EXPECT_EQ(info.channel_count, 1);
  EXPECT_EQ(info.timepoint_count, 1);
  EXPECT_EQ(info.type, c.type);
  EXPECT_TRUE(info.voxel_size_from_file);
  EXPECT_EQ(info.voxel_size_um.x, 0.25);
  EXPECT_EQ(info.voxel_size_um.y, 0.5);
  if (c.dims.z > 1) {
    EXPECT_EQ(info.voxel_size_um.z, 1.7);
  }
  ASSERT_EQ(back->dims(), c.dims);
  ASSERT_EQ(back->byte_size(), original.byte_size());
  EXPECT_EQ(std::memcmp(back->bytes().data(), original.bytes().data(), original.byte_size()), 0);
}

INSTANTIATE_TEST_SUITE_P(Types, WriteTiffRoundTrip,
                         ::testing::Values(TypeCase{core::DataType::kU8, {37, 21, 5}},
                                           TypeCase{core::DataType::kU16, {64, 300, 3}},  // several strips
                                           TypeCase{core::DataType::kF32, {19, 7, 4}},
                                           TypeCase{core::DataType::kU8, {9, 5, 1}}),  // one slice
                         [](const auto& info) {
                           return std::string(core::data_type_name(info.param.type)) + "_" +
                                  std::to_string(info.param.dims.z) + "slices";
                         });

TEST(WriteTiff, OtherVoxelSizesWithinFloatPrecision) {
  ScratchDir dir;
  const core::Volume v = patterned({8, 8, 3}, core::DataType::kU8, {0.3, 0.0715, 0.42});
  ASSERT_TRUE(write_tiff(dir / "a.tif", v).ok());
  core::DatasetInfo info;
  ASSERT_TRUE(read_back(dir / "a.tif", &info));
  EXPECT_NEAR(info.voxel_size_um.x, 0.3, 0.3 * 2e-7);
  EXPECT_NEAR(info.voxel_size_um.y, 0.0715, 0.0715 * 2e-7);
  EXPECT_EQ(info.voxel_size_um.z, 0.42);
}

TEST(WriteTiff, FloatNonFiniteValuesSurvive) {
  ScratchDir dir;
  core::Volume v({4, 3, 2}, core::DataType::kF32, {1, 1, 1});
  auto f = v.as<float>();
  f[0] = std::numeric_limits<float>::quiet_NaN();
  f[1] = std::numeric_limits<float>::infinity();
  f[2] = -0.0f;
  f[3] = 3.0e38f;
  ASSERT_TRUE(write_tiff(dir / "f.tif", v).ok());
  auto back = read_back(dir / "f.tif");
  ASSERT_TRUE(back);
  EXPECT_EQ(std::memcmp(back->bytes().data(), v.bytes().data(), v.byte_size()), 0);
}

// What any TIFF reader sees: one Deflate page per slice, the ImageJ description on the first page,
// 32-bit unsigned samples for labels.
TEST(WriteTiffLabels, LayoutAndValuesThroughLibtiff) {
  ScratchDir dir;
  const glm::ivec3 dims{13, 6, 4};
  std::vector<std::uint32_t> labels(static_cast<std::size_t>(dims.x * dims.y * dims.z));
  for (std::size_t i = 0; i < labels.size(); ++i) labels[i] = i % 5 == 0 ? 0u : static_cast<std::uint32_t>(i * 2654435761u);
  labels[7] = 0xffffffffu;
  const fs::path path = dir / "labels.tif";
  auto written = write_tiff_labels(path, dims, {0.5, 0.5, 2.0}, labels);
  ASSERT_TRUE(written.ok()) << written.error().message;

  std::unique_ptr<TIFF, void (*)(TIFF*)> tif(TIFFOpen(path.c_str(), "r"), TIFFClose);
  ASSERT_TRUE(tif);
  std::vector<std::uint32_t> read(labels.size());
  int pages = 0;
  do {
    std::uint32_t w = 0, h = 0;
    std::uint16_t bits = 0, format = 0, compression = 0, unit = 0;
    float xres = 0;
    TIFFGetField(tif.get(), TIFFTAG_IMAGEWIDTH, &w);
    TIFFGetField(tif.get(), TIFFTAG_IMAGELENGTH, &h);
    TIFFGetField(tif.get(), TIFFTAG_BITSPERSAMPLE, &bits);
    TIFFGetFieldDefaulted(tif.get(), TIFFTAG_SAMPLEFORMAT, &format);
    TIFFGetField(tif.get(), TIFFTAG_COMPRESSION, &compression);
    TIFFGetField(tif.get(), TIFFTAG_XRESOLUTION, &xres);
    TIFFGetFieldDefaulted(tif.get(), TIFFTAG_RESOLUTIONUNIT, &unit);
    EXPECT_EQ(w, 13u);
    EXPECT_EQ(h, 6u);
    EXPECT_EQ(bits, 32);
    EXPECT_EQ(format, SAMPLEFORMAT_UINT);
    EXPECT_EQ(compression, COMPRESSION_ADOBE_DEFLATE);
    EXPECT_EQ(xres, 2.0f);
    EXPECT_EQ(unit, RESUNIT_NONE);
    if (pages == 0) {
      char* description = nullptr;
      ASSERT_TRUE(TIFFGetField(tif.get(), TIFFTAG_IMAGEDESCRIPTION, &description));
      EXPECT_EQ(std::string(description), "ImageJ=1.11a\nimages=4\nslices=4\nunit=micron\nspacing=2\nloop=false\n");
    }
    ASSERT_LT(pages, dims.z);
    for (std::uint32_t y = 0; y < h; ++y) {
      ASSERT_EQ(TIFFReadScanline(tif.get(), read.data() + (static_cast<std::size_t>(pages) * h + y) * w, y), 1);
    }
    ++pages;
  } while (TIFFReadDirectory(tif.get()));
  EXPECT_EQ(pages, dims.z);
  EXPECT_EQ(read, labels);
}

// core::Volume holds u8/u16/f32 only, so fluocast's own reader cannot load a u32 label volume as
// intensities: it refuses it with a clear error naming the file (never a crash or garbage).
TEST(WriteTiffLabels, OwnReaderRefusesLabelStacksClearly) {
  ScratchDir dir;
  const glm::ivec3 dims{8, 4, 3};
  std::vector<std::uint32_t> labels(static_cast<std::size_t>(dims.x * dims.y * dims.z), 70000u);
  const fs::path path = dir / "labels.tif";
  ASSERT_TRUE(write_tiff_labels(path, dims, {1, 1, 1}, labels).ok());
  auto opened = open_dataset(path.string());
  ASSERT_FALSE(opened.ok());
  EXPECT_EQ(opened.error().code, core::ErrorCode::kUnsupported);
  EXPECT_NE(opened.error().message.find("32-bit unsigned integer samples are not supported"), std::string::npos)
      << opened.error().message;
  EXPECT_NE(opened.error().message.find("labels.tif"), std::string::npos) << opened.error().message;
  EXPECT_EQ(opened.error().message.find((dir / "").parent_path().string()), std::string::npos) << opened.error().message;
}

TEST(WriteTiffLabels, CompressesLabelRuns) {
  ScratchDir dir;
  const glm::ivec3 dims{128, 128, 8};
  std::vector<std::uint32_t> labels(static_cast<std::size_t>(dims.x * dims.y * dims.z), 0u);
  for (std::size_t i = 0; i < labels.size() / 2; ++i) labels[i] = 123456u;
  ASSERT_TRUE(write_tiff_labels(dir / "l.tif", dims, {1, 1, 1}, labels).ok());
  EXPECT_LT(fs::file_size(dir / "l.tif"), labels.size() * 4 / 20);
}

TEST(WriteTiff, ReplacesAnExistingFileAndLeavesNoTemporaries) {
  ScratchDir dir;
  const fs::path path = dir / "out.tif";
  { std::ofstream(path) << "old contents"; }
  const core::Volume v = patterned({10, 10, 2}, core::DataType::kU16, {1, 1, 1});
  ASSERT_TRUE(write_tiff(path, v).ok());
  auto back = read_back(path);
  ASSERT_TRUE(back);
  EXPECT_EQ(std::memcmp(back->bytes().data(), v.bytes().data(), v.byte_size()), 0);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.tif"});
}

TEST(WriteTiff, BadInputIsAClearErrorAndTouchesNothing) {
  ScratchDir dir;
  const fs::path path = dir / "keep.tif";
  { std::ofstream(path) << "keep me"; }
  const auto unchanged = [&] {
    std::ifstream in(path);
    std::string s;
    std::getline(in, s);
    return s == "keep me";
  };

  // Labels that do not fill the dimensions.
  std::vector<std::uint32_t> few(10, 1u);
  auto e = write_tiff_labels(path, {4, 4, 4}, {1, 1, 1}, few);
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(e.error().message.find("keep.tif"), std::string::npos) << e.error().message;
  EXPECT_TRUE(unchanged());

  // Non-positive dimensions, NaN or zero voxel sizes.
  EXPECT_FALSE(write_tiff_labels(path, {0, 4, 4}, {1, 1, 1}, {}).ok());
  std::vector<std::uint32_t> ok(64, 1u);
  EXPECT_FALSE(write_tiff_labels(path, {4, 4, 4}, {std::nan(""), 1, 1}, ok).ok());
  EXPECT_FALSE(write_tiff_labels(path, {4, 4, 4}, {1, 0, 1}, ok).ok());
  EXPECT_FALSE(write_tiff(path, core::Volume{}).ok());
  EXPECT_TRUE(unchanged());

  // A missing folder names the file, not the folder.
  auto missing = write_tiff_labels(dir / "no" / "such" / "x.tif", {4, 4, 4}, {1, 1, 1}, ok);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, core::ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("x.tif"), std::string::npos);
  EXPECT_EQ(missing.error().message.find("such"), std::string::npos) << missing.error().message;

  // A folder in the way.
  fs::create_directory(dir / "folder.tif");
  EXPECT_FALSE(write_tiff_labels(dir / "folder.tif", {4, 4, 4}, {1, 1, 1}, ok).ok());
  EXPECT_TRUE(fs::is_directory(dir / "folder.tif"));

  auto names = dir.entries();
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"folder.tif", "keep.tif"}));
}

TEST(WriteTiff, ReadOnlyFolderIsAnError) {
  if (::geteuid() == 0) GTEST_SKIP() << "root ignores folder permissions";
  ScratchDir dir;
  fs::create_directory(dir / "ro");
  fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec);
  const core::Volume v = patterned({4, 4, 2}, core::DataType::kU8, {1, 1, 1});
  auto e = write_tiff(dir / "ro" / "x.tif", v);
  fs::permissions(dir / "ro", fs::perms::owner_all);
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.error().code, core::ErrorCode::kPermissionDenied);
}

}  // namespace
}  // namespace fluocast::io
