// TIFF-family readers on fixtures written at test time: every layout, compression and
// metadata flavour, checked voxel by voxel.
#include <gtest/gtest.h>

#include <cmath>

#include "io/imagej_metadata.hpp"
#include "io/open_dataset.hpp"
#include "io/text_utils.hpp"
#include "tiff_writer.hpp"

namespace fluocast::io {
namespace {

using test::TempDir;
using test::TiffSpec;
using test::write_tiff;

std::shared_ptr<core::Dataset> open_ok(const std::filesystem::path& p, const OpenOptions& o = {}) {
  auto d = open_dataset(p.string(), o);
  EXPECT_TRUE(d.ok()) << (d.ok() ? "" : d.error().message);
  return d.ok() ? d.value() : nullptr;
}

// Every voxel of channel c of timepoint t equals expected(c, z, x, y).
template <typename F>
void expect_voxels(core::Dataset& d, int t, F expected) {
  auto tp = d.timepoint(t);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  const auto& info = d.info();
  ASSERT_EQ(static_cast<int>(tp.value()->channels.size()), info.channel_count);
  for (int c = 0; c < info.channel_count; ++c) {
    const core::Volume& v = *tp.value()->channels[static_cast<std::size_t>(c)];
    ASSERT_EQ(v.dims(), info.dims);
    for (int z = 0; z < info.dims.z; ++z)
      for (int y = 0; y < info.dims.y; ++y)
        for (int x = 0; x < info.dims.x; ++x)
          ASSERT_EQ(v.raw(x, y, z), expected(c, z, x, y)) << "c=" << c << " z=" << z << " x=" << x << " y=" << y;
  }
}

struct Layout {
  const char* name;
  std::uint16_t compression;
  bool tiled, big;
  int bits, samples;
  std::uint16_t planar;
};

class TiffLayouts : public ::testing::TestWithParam<Layout> {};

TEST_P(TiffLayouts, ReadsEveryVoxel) {
  const Layout l = GetParam();
  TempDir dir;
  TiffSpec s;
  s.width = 37;  // not a multiple of the 16-pixel tiles
  s.height = 21;
  s.pages = 3;
  s.bits = l.bits;
  s.samples = l.samples;
  s.planar = l.planar;
  s.compression = l.compression;
  s.tiled = l.tiled;
  s.big_tiff = l.big;
  s.value = [&](int p, int c, int x, int y) { return (p * 1000 + c * 300 + x * 17 + y * 29) % (l.bits == 8 ? 256 : 4096); };
  write_tiff(dir / "stack.tif", s);
  auto d = open_ok(dir / "stack.tif");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->info().format, "tiff");
  EXPECT_EQ(d->info().dims, glm::ivec3(37, 21, 3));
  EXPECT_EQ(d->info().channel_count, l.samples);
  EXPECT_EQ(d->info().timepoint_count, 1);
  EXPECT_EQ(d->info().type, l.bits == 8 ? core::DataType::kU8 : core::DataType::kU16);
  EXPECT_FALSE(d->info().voxel_size_from_file);
  EXPECT_EQ(d->info().voxel_size_um, glm::dvec3(1.0));
  expect_voxels(*d, 0, [&](int c, int z, int x, int y) { return s.value(z, c, x, y); });
}

INSTANTIATE_TEST_SUITE_P(
    All, TiffLayouts,
    ::testing::Values(Layout{"none", COMPRESSION_NONE, false, false, 16, 1, PLANARCONFIG_CONTIG},
                      Layout{"lzw", COMPRESSION_LZW, false, false, 16, 1, PLANARCONFIG_CONTIG},
                      Layout{"deflate", COMPRESSION_ADOBE_DEFLATE, false, false, 8, 1, PLANARCONFIG_CONTIG},
                      Layout{"packbits", COMPRESSION_PACKBITS, false, false, 8, 1, PLANARCONFIG_CONTIG},
                      Layout{"tiled", COMPRESSION_NONE, true, false, 16, 1, PLANARCONFIG_CONTIG},
                      Layout{"tiled_lzw", COMPRESSION_LZW, true, false, 8, 1, PLANARCONFIG_CONTIG},
                      Layout{"bigtiff", COMPRESSION_NONE, false, true, 16, 1, PLANARCONFIG_CONTIG},
                      Layout{"bigtiff_deflate_tiled", COMPRESSION_ADOBE_DEFLATE, true, true, 16, 1, PLANARCONFIG_CONTIG},
                      Layout{"rgb_contig", COMPRESSION_NONE, false, false, 8, 3, PLANARCONFIG_CONTIG},
                      Layout{"rgb_separate", COMPRESSION_LZW, false, false, 8, 3, PLANARCONFIG_SEPARATE},
                      Layout{"rgb_tiled_separate", COMPRESSION_NONE, true, false, 16, 3, PLANARCONFIG_SEPARATE},
                      Layout{"rgb_tiled_contig", COMPRESSION_PACKBITS, true, false, 8, 3, PLANARCONFIG_CONTIG}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(TiffReader, Float32StackAndRange) {
  TempDir dir;
  TiffSpec s;
  s.bits = 32;
  s.sample_format = SAMPLEFORMAT_IEEEFP;
  s.value = [](int p, int, int x, int y) { return 0.25 * p + 0.01 * x - 0.5 * y; };
  write_tiff(dir / "f.tif", s);
  auto d = open_ok(dir / "f.tif");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->info().type, core::DataType::kF32);
  expect_voxels(*d, 0, [&](int, int z, int x, int y) { return static_cast<double>(static_cast<float>(s.value(z, 0, x, y))); });
}

TEST(TiffReader, SignificantBitsFromTrueMaximum) {
  TempDir dir;
  TiffSpec s;
  s.value = [](int p, int, int x, int) { return p == 2 && x == 3 ? 4095.0 : 100.0; };  // 12-bit data in u16
  write_tiff(dir / "twelve.tif", s);
  auto d = open_ok(dir / "twelve.tif");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->info().significant_bits, 12);
  auto tp = d->timepoint(0);
  ASSERT_TRUE(tp.ok());
  EXPECT_DOUBLE_EQ(tp.value()->channels[0]->max_value(), 4095.0);
  EXPECT_NEAR(tp.value()->channels[0]->intensity_scale(), 65535.0 / 4095.0, 1e-9);  // SPEC §1: not dark
}

TEST(TiffReader, ResolutionInCentimetresGivesXY) {
  TempDir dir;
  TiffSpec s;
  s.pages = 1;
  s.x_resolution = 20000.0f;  // pixels per cm -> 0.5 µm
  s.y_resolution = 10000.0f;
  s.resolution_unit = RESUNIT_CENTIMETER;
  write_tiff(dir / "res.tif", s);
  auto d = open_ok(dir / "res.tif");
  ASSERT_TRUE(d);
  EXPECT_TRUE(d->info().voxel_size_from_file);
  EXPECT_NEAR(d->info().voxel_size_um.x, 0.5, 1e-6);
  EXPECT_NEAR(d->info().voxel_size_um.y, 1.0, 1e-6);
}

TEST(TiffReader, DefaultScreenResolutionIsNotACalibration) {
  TempDir dir;
  TiffSpec s;
  s.x_resolution = s.y_resolution = 72.0f;
  s.resolution_unit = RESUNIT_INCH;
  write_tiff(dir / "dpi.tif", s);
  auto d = open_ok(dir / "dpi.tif");
  ASSERT_TRUE(d);
  EXPECT_FALSE(d->info().voxel_size_from_file);
  EXPECT_EQ(d->info().voxel_size_um, glm::dvec3(1.0));
}

TEST(ImageJ, ParsesDescriptionWithEscapedMicron) {
  auto m = parse_imagej_description("ImageJ=1.54f\nimages=12\nchannels=2\nslices=3\nframes=2\nhyperstack=true\n"
                                    "unit=\\u00B5m\nspacing=0.25\nfinterval=1.5\n");
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->images, 12);
  EXPECT_EQ(m->channels, 2);
  EXPECT_EQ(m->slices, 3);
  EXPECT_EQ(m->frames, 2);
  EXPECT_EQ(m->unit, "µm");
  EXPECT_DOUBLE_EQ(*m->spacing, 0.25);
  EXPECT_DOUBLE_EQ(*m->frame_interval_s, 1.5);
  auto plain = parse_imagej_description("ImageJ=1.53\nimages=7\n");
  ASSERT_TRUE(plain.has_value());
  EXPECT_EQ(plain->slices, 7);
  EXPECT_FALSE(parse_imagej_description("hello").has_value());
}

TEST(ImageJ, HyperstackOrderAndCalibration) {
  TempDir dir;
  TiffSpec s;
  s.pages = 2 * 3 * 2;  // c=2, z=3, t=2, channel fastest
  s.description = "ImageJ=1.54f\nimages=12\nchannels=2\nslices=3\nframes=2\nhyperstack=true\nmode=color\n"
                  "unit=\\u00B5m\nspacing=0.75\nfinterval=2\nloop=false\n";
  s.x_resolution = 4.0f;  // pixels per µm -> 0.25 µm
  s.y_resolution = 4.0f;
  s.resolution_unit = RESUNIT_NONE;
  s.value = [](int p, int, int x, int y) { return p * 100 + x + y * 10; };
  write_tiff(dir / "hyper.tif", s);
  auto d = open_ok(dir / "hyper.tif");
  ASSERT_TRUE(d);
  const auto& info = d->info();
  EXPECT_EQ(info.format, "imagej");
  EXPECT_EQ(info.dims, glm::ivec3(8, 6, 3));
  EXPECT_EQ(info.channel_count, 2);
  EXPECT_EQ(info.timepoint_count, 2);
  EXPECT_TRUE(info.voxel_size_from_file);
  EXPECT_NEAR(info.voxel_size_um.x, 0.25, 1e-7);
  EXPECT_NEAR(info.voxel_size_um.z, 0.75, 1e-12);
  EXPECT_DOUBLE_EQ(info.time_interval_s, 2.0);
  for (int t = 0; t < 2; ++t) {
    expect_voxels(*d, t, [&](int c, int z, int x, int y) { return ((t * 3 + z) * 2 + c) * 100 + x + y * 10; });
  }
}

TEST(ImageJ, InconsistentCountsAreRefused) {
  TempDir dir;
  TiffSpec s;
  s.pages = 4;
  s.description = "ImageJ=1.54f\nimages=4\nchannels=3\nslices=2\n";
  write_tiff(dir / "bad.tif", s);
  auto d = open_dataset((dir / "bad.tif").string());
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.error().code, core::ErrorCode::kCorruptData);
  EXPECT_NE(d.error().message.find("bad.tif"), std::string::npos);
  EXPECT_NE(d.error().message.find("inconsistent"), std::string::npos);
  EXPECT_EQ(d.error().message.find(dir.path().string()), std::string::npos) << "leaks the folder path";
}

// ---- OME-TIFF ----
std::string ome_xml(const std::string& order, int z, int c, int t, const std::string& tiff_data) {
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?><OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\">"
         "<Image ID=\"Image:0\" Name=\"a\"><Pixels ID=\"Pixels:0\" DimensionOrder=\"" + order +
         "\" Type=\"uint16\" SizeX=\"8\" SizeY=\"6\" SizeZ=\"" + std::to_string(z) + "\" SizeC=\"" + std::to_string(c) +
         "\" SizeT=\"" + std::to_string(t) +
         "\" PhysicalSizeX=\"250\" PhysicalSizeXUnit=\"nm\" PhysicalSizeY=\"0.25\" PhysicalSizeZ=\"1.5\" "
         "PhysicalSizeZUnit=\"µm\" TimeIncrement=\"500\" TimeIncrementUnit=\"ms\">"
         "<Channel ID=\"Channel:0:0\" Name=\"DAPI\" ExcitationWavelength=\"405\" EmissionWavelength=\"450\" "
         "SamplesPerPixel=\"1\"/>"
         "<Channel ID=\"Channel:0:1\" Name=\"GFP\" ExcitationWavelength=\"0.488\" ExcitationWavelengthUnit=\"µm\" "
         "EmissionWavelength=\"510\" SamplesPerPixel=\"1\"/>" +
         tiff_data + "</Pixels></Image>"
         "<Image ID=\"Image:1\"><Pixels ID=\"Pixels:1\" DimensionOrder=\"XYZCT\" Type=\"uint16\" SizeX=\"8\" SizeY=\"6\" "
         "SizeZ=\"1\" SizeC=\"1\" SizeT=\"1\"><TiffData IFD=\"0\" PlaneCount=\"1\"/></Pixels></Image></OME>";
}

TEST(OmeTiff, DimensionOrderChannelsAndUnits) {
  TempDir dir;
  TiffSpec s;
  s.pages = 3 * 2 * 2;  // XYCZT: c fastest, then z, then t
  s.description = ome_xml("XYCZT", 3, 2, 2, "<TiffData/>");
  s.value = [](int p, int, int x, int y) { return p * 100 + x + 10 * y; };
  write_tiff(dir / "a.ome.tif", s);
  auto d = open_ok(dir / "a.ome.tif");
  ASSERT_TRUE(d);
  const auto& info = d->info();
  EXPECT_EQ(info.format, "ome-tiff");
  EXPECT_EQ(info.dims, glm::ivec3(8, 6, 3));
  EXPECT_EQ(info.channel_count, 2);
  EXPECT_EQ(info.timepoint_count, 2);
  EXPECT_NEAR(info.voxel_size_um.x, 0.25, 1e-12);
  EXPECT_NEAR(info.voxel_size_um.y, 0.25, 1e-12);
  EXPECT_NEAR(info.voxel_size_um.z, 1.5, 1e-12);
  EXPECT_TRUE(info.voxel_size_from_file);
  EXPECT_DOUBLE_EQ(info.time_interval_s, 0.5);
  ASSERT_EQ(info.channels.size(), 2u);
  EXPECT_EQ(info.channels[0].name, "DAPI");
  EXPECT_DOUBLE_EQ(*info.channels[0].excitation_nm, 405.0);
  EXPECT_DOUBLE_EQ(*info.channels[0].emission_nm, 450.0);
  EXPECT_EQ(info.channels[0].color, glm::vec3(0, 0, 1));  // < 440 nm: blue
  EXPECT_NEAR(*info.channels[1].excitation_nm, 488.0, 1e-9);
  EXPECT_EQ(info.channels[1].color, glm::vec3(0, 1, 0));
  for (int t = 0; t < 2; ++t) {
    expect_voxels(*d, t, [&](int c, int z, int x, int y) { return ((t * 3 + z) * 2 + c) * 100 + x + 10 * y; });
  }
  // The second Image is a separate series.
  OpenOptions second;
  second.series = 1;
  auto d1 = open_ok(dir / "a.ome.tif", second);
  ASSERT_TRUE(d1);
  EXPECT_EQ(d1->info().dims, glm::ivec3(8, 6, 1));
  EXPECT_FALSE(d1->info().voxel_size_from_file);
}

// Pyramidal OME-TIFF: each plane's SubIFDs are its reduced resolutions; they come with every
// timepoint (Timepoint::levels, over the same box), voxel for voxel.
TEST(OmeTiff, SubIfdPyramidLevels) {
  TempDir dir;
  TiffSpec s;
  s.pages = 3 * 2 * 2;
  s.description = ome_xml("XYZCT", 3, 2, 2, "<TiffData/>");
  s.sub_ifd_levels = 2;  // 8x6 -> 4x3 -> 2x1
  write_tiff(dir / "pyramid.ome.tif", s);
  auto d = open_ok(dir / "pyramid.ome.tif");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->info().dims, glm::ivec3(8, 6, 3));
  for (int t = 0; t < 2; ++t) {
    expect_voxels(*d, t, [&](int c, int z, int x, int y) { return s.value((t * 2 + c) * 3 + z, 0, x, y); });
    auto tp = d->timepoint(t);
    ASSERT_TRUE(tp.ok());
    ASSERT_EQ(tp.value()->levels.size(), 2u);
    for (int l = 1; l <= 2; ++l) {
      const auto& level = tp.value()->levels[static_cast<std::size_t>(l - 1)];
      ASSERT_EQ(level.size(), 2u);
      const glm::ivec3 dims{8 >> l, std::max(1, 6 >> l), 3};
      for (int c = 0; c < 2; ++c) {
        const core::Volume& v = *level[static_cast<std::size_t>(c)];
        ASSERT_EQ(v.dims(), dims);
        // Same box as the full resolution: 8 x 0.25, 6 x 0.25, 3 x 1.5 µm.
        EXPECT_NEAR(v.dims().x * v.spacing_um().x, 2.0, 1e-9);
        EXPECT_NEAR(v.dims().y * v.spacing_um().y, 1.5, 1e-9);
        EXPECT_NEAR(v.spacing_um().z, 1.5, 1e-9);
        for (int z = 0; z < 3; ++z)
          for (int y = 0; y < dims.y; ++y)
            for (int x = 0; x < dims.x; ++x)
              ASSERT_EQ(v.raw(x, y, z), s.level_value((t * 2 + c) * 3 + z, l, x, y)) << "l=" << l << " c=" << c;
      }
    }
  }
}

// Reduced resolutions are optional: a page without its SubIFDs drops them, never the timepoint.
TEST(OmeTiff, MissingSubIfdsLoseOnlyTheLevels) {
  TempDir dir;
  TiffSpec s;
  s.pages = 3 * 2 * 2;
  s.description = ome_xml("XYZCT", 3, 2, 2, "<TiffData/>");
  s.sub_ifd_levels = 1;
  s.sub_ifds_missing_on_page = 7;  // t = 1, c = 0, z = 1
  write_tiff(dir / "holes.ome.tif", s);
  auto d = open_ok(dir / "holes.ome.tif");
  ASSERT_TRUE(d);
  for (int t = 0; t < 2; ++t) {
    expect_voxels(*d, t, [&](int c, int z, int x, int y) { return s.value((t * 2 + c) * 3 + z, 0, x, y); });
    auto tp = d->timepoint(t);
    ASSERT_TRUE(tp.ok());
    EXPECT_EQ(tp.value()->levels.size(), t == 0 ? 1u : 0u) << "t=" << t;
  }
}

TEST(OmeTiff, TiffDataAcrossFiles) {
  TempDir dir;
  // Two timepoints, one per file; the XML in the first maps t=1 to the second file.
  const std::string td = "<TiffData FirstT=\"0\" IFD=\"0\" PlaneCount=\"2\"><UUID FileName=\"p0.ome.tif\">urn:a</UUID></TiffData>"
                         "<TiffData FirstT=\"1\" IFD=\"0\" PlaneCount=\"2\"><UUID FileName=\"p1.ome.tif\">urn:b</UUID></TiffData>";
  for (int f = 0; f < 2; ++f) {
    TiffSpec s;
    s.pages = 2;  // XYZCT with z=2, c=1
    s.description = ome_xml("XYZCT", 2, 1, 2, td);
    s.value = [f](int p, int, int x, int) { return f * 1000 + p * 100 + x; };
    write_tiff(dir / ("p" + std::to_string(f) + ".ome.tif"), s);
  }
  auto d = open_ok(dir / "p0.ome.tif");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->info().timepoint_count, 2);
  expect_voxels(*d, 1, [](int, int z, int x, int) { return 1000 + z * 100 + x; });
  // A missing companion file or a path outside the folder is a clear error.
  std::filesystem::remove(dir / "p1.ome.tif");
  auto broken = open_dataset((dir / "p0.ome.tif").string());
  ASSERT_FALSE(broken.ok());
  EXPECT_NE(broken.error().message.find("p1.ome.tif"), std::string::npos);
}

TEST(OmeTiff, BadXmlAndMissingPlanes) {
  TempDir dir;
  TiffSpec s;
  s.pages = 2;
  s.description = ome_xml("XYZCT", 3, 1, 1, "<TiffData IFD=\"0\" PlaneCount=\"2\"/>");  // z=2 has no page
  write_tiff(dir / "gap.ome.tif", s);
  auto gap = open_dataset((dir / "gap.ome.tif").string());
  ASSERT_FALSE(gap.ok());
  EXPECT_NE(gap.error().message.find("no page"), std::string::npos);
  s.description = "<OME><Image><Pixels SizeX=\"8\"";  // truncated XML
  write_tiff(dir / "cut.ome.tif", s);
  auto cut = open_dataset((dir / "cut.ome.tif").string());
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.error().message.find("OME-XML"), std::string::npos);
  s.description = ome_xml("XYZCT", 2, 1, 1, "<TiffData IFD=\"0\" PlaneCount=\"2\"><UUID FileName=\"../x.tif\">u</UUID></TiffData>");
  write_tiff(dir / "escape.ome.tif", s);
  auto escape = open_dataset((dir / "escape.ome.tif").string());
  ASSERT_FALSE(escape.ok());
  EXPECT_EQ(escape.error().code, core::ErrorCode::kPermissionDenied);
}

// ---- Zeiss LSM ----
std::vector<std::uint8_t> lsm_info(int x, int y, int z, int c, int t, double voxel_m, double voxel_z_m) {
  std::vector<std::uint8_t> b(512, 0);
  auto put32 = [&](std::size_t at, std::uint32_t v) { std::memcpy(b.data() + at, &v, 4); };
  auto putd = [&](std::size_t at, double v) { std::memcpy(b.data() + at, &v, 8); };
  put32(0, 0x0400494C);
  put32(4, 512);
  put32(8, x);
  put32(12, y);
  put32(16, z);
  put32(20, c);
  put32(24, t);
  put32(28, 2);  // 12-bit
  putd(40, voxel_m);
  putd(48, voxel_m);
  putd(56, voxel_z_m);
  putd(112, 3.0);
  return b;
}

TEST(Lsm, ThumbnailsSkippedMetadataAndNames) {
  TempDir dir;
  TiffSpec s;
  s.pages = 2 * 3;  // z=3, t=2
  s.samples = 2;
  s.planar = PLANARCONFIG_SEPARATE;
  s.thumbnails = true;
  s.lsm_info = lsm_info(8, 6, 3, 2, 2, 0.2e-6, 1.0e-6);
  s.value = [](int p, int c, int x, int y) { return p * 100 + c * 1000 + x + y * 10; };
  const auto path = dir / "scan.lsm";
  write_tiff(path, s);
  // Append a channel colors/names block and point OffsetChannelColorsAndNames (at 108) to it.
  std::string bytes = test::read_bytes(path);
  const std::uint32_t block_at = static_cast<std::uint32_t>(bytes.size());
  std::string block(24, '\0');
  auto put32 = [](std::string& s, std::size_t at, std::uint32_t v) { std::memcpy(s.data() + at, &v, 4); };
  put32(block, 4, 2);   // colors
  put32(block, 8, 2);   // names
  put32(block, 12, 24); // colors offset
  block += std::string("\x00\xff\x00\x00\xff\x00\xff\x00", 8);  // green, magenta (RGBA)
  put32(block, 16, static_cast<std::uint32_t>(block.size()));
  for (const std::string name : {"Ch1-T1", "Ch2-T2"}) {
    std::string len(4, '\0');
    put32(len, 0, static_cast<std::uint32_t>(name.size() + 1));
    block += len + name + std::string(1, '\0');
  }
  put32(block, 0, static_cast<std::uint32_t>(block.size()));
  const std::string magic("\x4c\x49\x00\x04", 4);
  const auto info_at = bytes.find(magic);
  ASSERT_NE(info_at, std::string::npos);
  put32(bytes, info_at + 108, block_at);
  test::write_bytes(path, bytes + block);

  auto d = open_ok(path);
  ASSERT_TRUE(d);
  const auto& info = d->info();
  EXPECT_EQ(info.format, "lsm");
  EXPECT_EQ(info.dims, glm::ivec3(8, 6, 3));
  EXPECT_EQ(info.channel_count, 2);
  EXPECT_EQ(info.timepoint_count, 2);
  EXPECT_NEAR(info.voxel_size_um.x, 0.2, 1e-9);
  EXPECT_NEAR(info.voxel_size_um.z, 1.0, 1e-9);
  EXPECT_TRUE(info.voxel_size_from_file);
  EXPECT_DOUBLE_EQ(info.time_interval_s, 3.0);
  EXPECT_EQ(info.channels[0].name, "Ch1-T1");
  EXPECT_EQ(info.channels[1].name, "Ch2-T2");
  EXPECT_EQ(info.channels[0].color, glm::vec3(0, 1, 0));
  EXPECT_EQ(info.channels[1].color, glm::vec3(1, 0, 1));
  EXPECT_EQ(info.significant_bits, 12);  // data type 2 = 12-bit and the data fits
  expect_voxels(*d, 1, [](int c, int z, int x, int y) { return (3 + z) * 100 + c * 1000 + x + y * 10; });
}

TEST(Lsm, DeclaredPlanesBeyondTheFileAreRefused) {
  TempDir dir;
  TiffSpec s;
  s.pages = 2;
  s.lsm_info = lsm_info(8, 6, 5, 1, 1, 1e-6, 1e-6);
  write_tiff(dir / "short.lsm", s);
  auto d = open_dataset((dir / "short.lsm").string());
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find("short.lsm"), std::string::npos);
}

TEST(TextUtils, NaturalOrderAndUnits) {
  EXPECT_TRUE(natural_less("z2.tif", "z10.tif"));
  EXPECT_FALSE(natural_less("z10.tif", "z2.tif"));
  EXPECT_TRUE(natural_less("a_T9_x", "a_T10_x"));
  EXPECT_TRUE(natural_less("s1", "s01"));
  EXPECT_DOUBLE_EQ(*micrometres_per_unit("nm"), 1e-3);
  EXPECT_DOUBLE_EQ(*micrometres_per_unit("micron"), 1.0);
  EXPECT_DOUBLE_EQ(*micrometres_per_unit("\\u00B5m"), 1.0);
  EXPECT_DOUBLE_EQ(*micrometres_per_unit("µm"), 1.0);
  EXPECT_DOUBLE_EQ(*micrometres_per_unit("mm"), 1e3);
  EXPECT_FALSE(micrometres_per_unit("pixel").has_value());
  EXPECT_FALSE(parse_double("1.5x").has_value());
  EXPECT_FALSE(parse_double("nan").has_value());
}

}  // namespace
}  // namespace fluocast::io
