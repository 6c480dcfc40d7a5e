// The real microscopy files in shared/data/real (README there lists the metadata asserted
// here, read with tifffile/olefile). Skipped when the folder is absent.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <numeric>

#include "io/open_dataset.hpp"
#include "tiff_writer.hpp"

namespace fluocast::io {
namespace {

std::filesystem::path real_dir() {
  if (const char* env = std::getenv("FLUOCAST_REAL_DATA")) return env;
  return FLUOCAST_REAL_DATA_DIR;
}

std::shared_ptr<core::Dataset> open_real(const std::string& relative) {
  const auto path = real_dir() / relative;
  if (!std::filesystem::exists(path)) return nullptr;
  auto d = open_dataset(path.string());
  EXPECT_TRUE(d.ok()) << relative << ": " << (d.ok() ? "" : d.error().message);
  return d.ok() ? d.value() : nullptr;
}

#define OPEN_OR_SKIP(var, rel)                                                               \
  if (!std::filesystem::exists(real_dir() / (rel))) GTEST_SKIP() << "real data absent: " << (rel); \
  auto var = open_real(rel);                                                                 \
  ASSERT_TRUE(var)

struct ChannelStats { double max; std::uint64_t sum; };

std::vector<ChannelStats> stats(core::Dataset& d) {
  auto tp = d.timepoint(0);
  EXPECT_TRUE(tp.ok());
  std::vector<ChannelStats> out;
  if (!tp) return out;
  for (const auto& ch : tp.value()->channels) {
    std::uint64_t sum = 0;
    for (int z = 0; z < ch->dims().z; ++z)
      for (int y = 0; y < ch->dims().y; ++y)
        for (int x = 0; x < ch->dims().x; ++x) sum += static_cast<std::uint64_t>(ch->raw(x, y, z));
    out.push_back({ch->max_value(), sum});
  }
  return out;
}

TEST(RealFiles, NeubiasImageJHyperstack) {
  OPEN_OR_SKIP(d, "neubias/xyzc_16bit__dna_conf_wf.tif");
  const auto& info = d->info();
  EXPECT_EQ(info.format, "imagej");
  EXPECT_EQ(info.dims, glm::ivec3(133, 130, 45));
  EXPECT_EQ(info.channel_count, 2);
  EXPECT_EQ(info.timepoint_count, 1);
  EXPECT_EQ(info.type, core::DataType::kU16);
  EXPECT_EQ(info.significant_bits, 16);  // true max 61711
  EXPECT_TRUE(info.voxel_size_from_file);
  EXPECT_NEAR(info.voxel_size_um.x, 0.5118778700352326, 1e-7);  // resolution tags, unit "micron"
  EXPECT_NEAR(info.voxel_size_um.y, 0.5118778700352326, 1e-7);
  EXPECT_NEAR(info.voxel_size_um.z, 0.4994126016284111, 1e-12);  // spacing=
  const auto s = stats(*d);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].max, 61711);
  EXPECT_EQ(s[1].max, 7480);
  EXPECT_EQ(s[0].sum, 348677558u);  // bit-exact against tifffile, channel de-interleaving included
  EXPECT_EQ(s[1].sum, 750937956u);
}

TEST(RealFiles, DerivedOmeTiffMatchesTheHyperstack) {
  OPEN_OR_SKIP(d, "derived/neubias_xyzc_16bit__dna_conf_wf.ome.tif");
  const auto& info = d->info();
  EXPECT_EQ(info.format, "ome-tiff");
  EXPECT_EQ(info.dims, glm::ivec3(133, 130, 45));
  EXPECT_EQ(info.channel_count, 2);
  EXPECT_NEAR(info.voxel_size_um.x, 0.5118778700352326, 1e-12);  // PhysicalSizeX, µm
  EXPECT_NEAR(info.voxel_size_um.z, 0.4994126016284111, 1e-12);
  EXPECT_EQ(info.channels[0].name, "confocal");
  EXPECT_EQ(info.channels[1].name, "widefield");
  const auto s = stats(*d);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].sum, 348677558u);
  EXPECT_EQ(s[1].sum, 750937956u);
}

TEST(RealFiles, ZeissLsmWithThumbnail) {
  OPEN_OR_SKIP(d, "omio/032113-18.lsm");
  const auto& info = d->info();
  EXPECT_EQ(info.format, "lsm");
  EXPECT_EQ(info.dims, glm::ivec3(512, 512, 1));  // thumbnail page skipped
  EXPECT_EQ(info.channel_count, 3);
  EXPECT_EQ(info.type, core::DataType::kU8);
  EXPECT_TRUE(info.voxel_size_from_file);  // VoxelSizeZ 1e-19 m is "unset" but there is one slice
  EXPECT_NEAR(info.voxel_size_um.x, 1.0378322762047988, 1e-12);
  EXPECT_NEAR(info.voxel_size_um.y, 1.0378322762047988, 1e-12);
  ASSERT_EQ(info.channels.size(), 3u);
  EXPECT_EQ(info.channels[0].name, "Ch1-T1");
  EXPECT_EQ(info.channels[1].name, "Ch2-T2");
  EXPECT_EQ(info.channels[2].name, "T PMT-T2");
  EXPECT_EQ(info.channels[0].color, glm::vec3(0, 0, 1));  // the file's channel colors
  EXPECT_EQ(info.channels[1].color, glm::vec3(1, 0, 0));
  EXPECT_EQ(info.channels[2].color, glm::vec3(1, 1, 1));
  const auto s = stats(*d);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].max, 255);
  EXPECT_EQ(s[1].max, 163);
  EXPECT_EQ(s[0].sum, 2849801u);
  EXPECT_EQ(s[1].sum, 1023615u);
  EXPECT_EQ(s[2].sum, 15355859u);
}

TEST(RealFiles, OlympusOib) {
  OPEN_OR_SKIP(d, "oiffile/test.oib");
  const auto& info = d->info();
  EXPECT_EQ(info.format, "oib");
  EXPECT_EQ(info.dims, glm::ivec3(256, 256, 1));
  EXPECT_EQ(info.channel_count, 3);
  EXPECT_EQ(info.timepoint_count, 1);
  EXPECT_EQ(info.type, core::DataType::kU16);
  EXPECT_EQ(info.significant_bits, 12);  // ValidBitCounts=12
  EXPECT_TRUE(info.voxel_size_from_file);
  EXPECT_DOUBLE_EQ(info.voxel_size_um.x, 0.177);
  EXPECT_DOUBLE_EQ(info.voxel_size_um.y, 0.177);
  ASSERT_EQ(info.channels.size(), 3u);
  EXPECT_EQ(info.channels[0].name, "CH1");
  EXPECT_EQ(info.channels[1].name, "CH2");
  EXPECT_EQ(info.channels[2].name, "TD1");
  EXPECT_DOUBLE_EQ(*info.channels[0].excitation_nm, 488.0);
  EXPECT_DOUBLE_EQ(*info.channels[1].excitation_nm, 543.0);
  EXPECT_DOUBLE_EQ(*info.channels[1].emission_nm, 572.0);
  EXPECT_FALSE(info.channels[0].emission_nm.has_value());
  const auto s = stats(*d);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].max, 820);
  EXPECT_EQ(s[1].max, 72);
  EXPECT_EQ(s[2].max, 620);
  EXPECT_EQ(s[0].sum, 1458233u);
  EXPECT_EQ(s[1].sum, 92526u);
  EXPECT_EQ(s[2].sum, 21348604u);
}

TEST(RealFiles, UnsupportedFormatsSayWhat) {
  for (const char* rel : {"czitools/CellDivision_T3_Z5_CH2_X240_Y170.czi", "arcadia/example-zstack.nd2"}) {
    if (!std::filesystem::exists(real_dir() / rel)) GTEST_SKIP() << "real data absent";
    auto d = open_dataset((real_dir() / rel).string());
    ASSERT_FALSE(d.ok());
    EXPECT_EQ(d.error().code, core::ErrorCode::kUnsupported);
    EXPECT_NE(d.error().message.find("unrecognized format"), std::string::npos);
  }
}

// Truncated copies of the real files: a clear error naming the file, never a crash.
TEST(RealFiles, TruncatedCopiesFailCleanly) {
  const char* files[] = {"oiffile/test.oib", "omio/032113-18.lsm", "neubias/xyzc_16bit__dna_conf_wf.tif",
                         "derived/neubias_xyzc_16bit__dna_conf_wf.ome.tif"};
  if (!std::filesystem::exists(real_dir() / files[0])) GTEST_SKIP() << "real data absent";
  test::TempDir dir;
  for (const char* rel : files) {
    const std::string bytes = test::read_bytes(real_dir() / rel);
    for (double fraction : {0.05, 0.5, 0.97}) {
      const auto name = std::filesystem::path(rel).filename();
      test::write_bytes(dir / name.string(), bytes.substr(0, static_cast<std::size_t>(bytes.size() * fraction)));
      auto d = open_dataset((dir / name.string()).string());
      ASSERT_FALSE(d.ok()) << rel << " cut at " << fraction;
      EXPECT_NE(d.error().message.find(name.string()), std::string::npos) << d.error().message;
    }
  }
}

}  // namespace
}  // namespace fluocast::io
