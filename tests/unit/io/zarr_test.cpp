// OME-Zarr / zarr v2: metadata, every codec and dtype, partial edge chunks, missing chunks as
// fill_value, multiscale levels, and bad input of every kind (clear errors, no paths).
#include <gtest/gtest.h>

#include <glm/common.hpp>

#include "io/ome_zarr.hpp"
#include "io/open_dataset.hpp"
#include "io/zarr_metadata.hpp"
#include "zarr_writer.hpp"

namespace fluocast::io {
namespace {

using test::TempDir;
using test::ZarrSpec;

double pattern(const std::vector<std::int64_t>& i) {  // t, c, z, y, x
  return static_cast<double>((i[0] * 7 + i[1] * 3 + i[2] * 5 + i[3] * 11 + i[4] * 13) % 251);
}

ZarrSpec small_5d(const std::string& compressor) {
  ZarrSpec s;
  s.shape = {2, 2, 5, 7, 9};
  s.chunks = {1, 1, 2, 3, 4};  // edge chunks are partial on z, y and x
  s.compressor = compressor;
  s.value = pattern;
  return s;
}

void expect_pattern(const core::Timepoint& tp, int t, double scale = 1.0) {
  ASSERT_EQ(tp.channels.size(), 2u);
  for (int c = 0; c < 2; ++c) {
    const core::Volume& v = *tp.channels[static_cast<std::size_t>(c)];
    ASSERT_EQ(v.dims(), glm::ivec3(9, 7, 5));
    for (int z = 0; z < 5; ++z)
      for (int y = 0; y < 7; ++y)
        for (int x = 0; x < 9; ++x) {
          ASSERT_EQ(v.raw(x, y, z), scale * pattern({t, c, z, y, x})) << "t" << t << " c" << c << " at " << x << "," << y << "," << z;
        }
  }
}

TEST(OmeZarr, EveryCompressorReadsTheSameVoxels) {
  for (const char* compressor : {"blosc", "zstd", "gzip", "zlib", "raw"}) {
    SCOPED_TRACE(compressor);
    TempDir dir;
    test::write_ome_zarr(dir / "img.zarr", small_5d(compressor), 1, {2.0, 0.5, 0.25});
    auto d = open_dataset((dir / "img.zarr").string());
    ASSERT_TRUE(d.ok()) << d.error().message;
    const auto& info = d.value()->info();
    EXPECT_EQ(info.format, "ome-zarr");
    EXPECT_EQ(info.name, "cells");
    EXPECT_EQ(info.dims, glm::ivec3(9, 7, 5));
    EXPECT_EQ(info.channel_count, 2);
    EXPECT_EQ(info.timepoint_count, 2);
    EXPECT_EQ(info.type, core::DataType::kU16);
    EXPECT_EQ(info.voxel_size_um, glm::dvec3(0.25, 0.5, 2.0));
    EXPECT_TRUE(info.voxel_size_from_file);
    for (int t = 0; t < 2; ++t) {
      auto tp = d.value()->timepoint(t);
      ASSERT_TRUE(tp.ok()) << tp.error().message;
      expect_pattern(*tp.value(), t);
    }
  }
}

TEST(OmeZarr, DtypesByteOrderAndNestedChunkKeys) {
  for (const char* dtype : {"|u1", ">u2", "<f4", ">f4"}) {
    SCOPED_TRACE(dtype);
    TempDir dir;
    ZarrSpec s = small_5d("zstd");
    s.dtype = dtype;
    s.separator = "/";
    test::write_ome_zarr(dir / "img.zarr", s, 1, {1.0, 1.0, 1.0});
    auto d = open_dataset((dir / "img.zarr").string());
    ASSERT_TRUE(d.ok()) << d.error().message;
    EXPECT_EQ(d.value()->info().type, dtype[1] == 'u' && dtype[2] == '1' ? core::DataType::kU8
                                      : dtype[1] == 'u'                  ? core::DataType::kU16
                                                                         : core::DataType::kF32);
    auto tp = d.value()->timepoint(1);
    ASSERT_TRUE(tp.ok()) << tp.error().message;
    expect_pattern(*tp.value(), 1);
  }
}

TEST(OmeZarr, MissingChunksHoldFillValue) {
  TempDir dir;
  ZarrSpec s = small_5d("blosc");
  s.fill_value = "42";
  s.skip_chunks = {"0.1.2.2.2"};  // t0 c1: z 4, y 6, x 8 (the far corner, a partial chunk)
  test::write_ome_zarr(dir / "img.zarr", s, 1, {1.0, 1.0, 1.0});
  auto d = open_dataset((dir / "img.zarr").string());
  ASSERT_TRUE(d.ok()) << d.error().message;
  auto tp = d.value()->timepoint(0);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  EXPECT_EQ(tp.value()->channels[1]->raw(8, 6, 4), 42.0);
  EXPECT_EQ(tp.value()->channels[1]->raw(7, 6, 4), pattern({0, 1, 4, 6, 7}));
  EXPECT_EQ(tp.value()->channels[0]->raw(8, 6, 4), pattern({0, 0, 4, 6, 8}));
}

TEST(OmeZarr, MultiscaleLevelsAndBoxReads) {
  TempDir dir;
  ZarrSpec s = small_5d("blosc");
  s.shape = {1, 1, 8, 16, 16};
  s.chunks = {1, 1, 4, 8, 8};
  test::write_ome_zarr(dir / "img.zarr", s, 3, {2.0, 0.5, 0.5}, /*halve_z=*/false);
  auto image = OmeZarrImage::open(dir / "img.zarr", {});
  ASSERT_TRUE(image.ok()) << image.error().message;
  const auto& levels = image.value()->levels();
  ASSERT_EQ(levels.size(), 3u);
  EXPECT_EQ(levels[1].dims, glm::ivec3(8, 8, 8));
  EXPECT_EQ(levels[2].dims, glm::ivec3(4, 4, 8));
  EXPECT_EQ(levels[2].voxel_um, glm::dvec3(2.0, 2.0, 2.0));
  // A box touching one chunk of level 0 reads only that chunk.
  const std::uint64_t before = image.value()->chunks_read();
  std::vector<std::byte> box(3 * 2 * 2 * 2);
  ASSERT_TRUE(image.value()->read_box(0, 0, 0, {9, 1, 5}, {3, 2, 2}, box).ok());
  EXPECT_EQ(image.value()->chunks_read() - before, 1u);
  const auto* v = reinterpret_cast<const std::uint16_t*>(box.data());
  EXPECT_EQ(v[0], pattern({0, 0, 5, 1, 9}));
  EXPECT_EQ(v[3 * 2 * 2 - 1], pattern({0, 0, 6, 2, 11}));
}

// Raw (uncompressed) chunks are read only from the box's first byte in them to its last, straight
// into the chunk buffer: every box (thin slabs, apron-like edges, either byte order, a missing
// chunk) equals the same box of the whole read, and a raw chunk of the wrong size stays an error.
TEST(OmeZarr, RawChunksReadOnlyTheBoxesPartAndEqualTheWholeRead) {
  for (const char* dtype : {"<u2", ">u2"}) {
    SCOPED_TRACE(dtype);
    TempDir dir;
    ZarrSpec s = small_5d("raw");
    s.dtype = dtype;
    s.shape = {1, 1, 8, 16, 16};
    s.chunks = {1, 1, 4, 8, 8};
    s.fill_value = "7";
    s.skip_chunks = {"0.0.1.1.0"};
    test::write_ome_zarr(dir / "img.zarr", s, 1, {1.0, 1.0, 1.0});
    auto image = OmeZarrImage::open(dir / "img.zarr", {});
    ASSERT_TRUE(image.ok()) << image.error().message;
    std::vector<std::byte> whole(16 * 16 * 8 * 2);
    ASSERT_TRUE(image.value()->read_box(0, 0, 0, {0, 0, 0}, {16, 16, 8}, whole).ok());
    const auto* w = reinterpret_cast<const std::uint16_t*>(whole.data());
    EXPECT_EQ(w[(5 * 16 + 9) * 16 + 3], 7u) << "the missing chunk holds fill_value";
    EXPECT_EQ(w[(1 * 16 + 2) * 16 + 3], pattern({0, 0, 1, 2, 3}));
    int boxes = 0;
    for (const glm::ivec3 lo : {glm::ivec3(0, 0, 3), glm::ivec3(6, 7, 3), glm::ivec3(1, 0, 0), glm::ivec3(7, 7, 7)})
      for (const glm::ivec3 size : {glm::ivec3(9, 9, 1), glm::ivec3(2, 9, 2), glm::ivec3(9, 2, 5), glm::ivec3(1, 1, 1)}) {
        const glm::ivec3 clipped = glm::min(size, glm::ivec3(16, 16, 8) - lo);
        std::vector<std::byte> box(static_cast<std::size_t>(clipped.x) * clipped.y * clipped.z * 2);
        ASSERT_TRUE(image.value()->read_box(0, 0, 0, lo, clipped, box).ok());
        const auto* b = reinterpret_cast<const std::uint16_t*>(box.data());
        for (int z = 0; z < clipped.z; ++z)
          for (int y = 0; y < clipped.y; ++y)
            for (int x = 0; x < clipped.x; ++x) {
              ASSERT_EQ(b[(z * clipped.y + y) * clipped.x + x], w[((lo.z + z) * 16 + lo.y + y) * 16 + lo.x + x])
                  << "box at " << lo.x << "," << lo.y << "," << lo.z << " voxel " << x << "," << y << "," << z;
            }
        ++boxes;
      }
    EXPECT_EQ(boxes, 16);
    // A raw chunk cut short: the box that needs it says which chunk, even when it needs only its start.
    test::write_bytes(dir / "img.zarr" / "0" / "0.0.0.0.0", std::string(100, '\0'));
    std::vector<std::byte> one(2);
    auto cut = image.value()->read_box(0, 0, 0, {0, 0, 0}, {1, 1, 1}, one);
    ASSERT_FALSE(cut.ok());
    EXPECT_EQ(cut.error().code, core::ErrorCode::kCorruptData);
    EXPECT_NE(cut.error().message.find("chunk 0.0.0.0.0 (raw) holds 100 bytes, expected 512"), std::string::npos)
        << cut.error().message;
    EXPECT_EQ(cut.error().message.find(dir.path().string()), std::string::npos) << "no path";
  }
}

TEST(OmeZarr, PlainArrayAndBioformats2rawLayout) {
  TempDir dir;
  ZarrSpec s;
  s.shape = {3, 4, 5};  // z, y, x
  s.chunks = {2, 2, 2};
  s.compressor = "gzip";
  s.value = [](const std::vector<std::int64_t>& i) { return static_cast<double>(i[0] * 100 + i[1] * 10 + i[2]); };
  test::write_zarr_array(dir / "plain.zarr", s);
  auto d = open_dataset((dir / "plain.zarr").string());
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_EQ(d.value()->info().format, "zarr");
  EXPECT_EQ(d.value()->info().dims, glm::ivec3(5, 4, 3));
  EXPECT_FALSE(d.value()->info().voxel_size_from_file);
  auto tp = d.value()->timepoint(0);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  EXPECT_EQ(tp.value()->channels[0]->raw(4, 3, 2), 234.0);

  test::write_ome_zarr(dir / "b2r.zarr" / "0", small_5d("zlib"), 1, {1.0, 1.0, 1.0});
  test::write_bytes(dir / "b2r.zarr" / ".zattrs", "{\"bioformats2raw.layout\": 3}");
  auto b = open_dataset((dir / "b2r.zarr").string());
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ(b.value()->info().dims, glm::ivec3(9, 7, 5));
}

TEST(OmeZarr, OmeroChannelsAndUnits) {
  TempDir dir;
  test::write_ome_zarr(dir / "img.zarr", small_5d("raw"), 1, {1.0, 1.0, 1.0}, true,
                       R"(, "omero": {"channels": [{"label": "DAPI", "color": "0000FF"}, {"label": "GFP", "color": "00FF00"}]})");
  auto d = open_dataset((dir / "img.zarr").string());
  ASSERT_TRUE(d.ok()) << d.error().message;
  const auto& ch = d.value()->info().channels;
  ASSERT_EQ(ch.size(), 2u);
  EXPECT_EQ(ch[0].name, "DAPI");
  EXPECT_EQ(ch[1].color, glm::vec3(0.0f, 1.0f, 0.0f));

  auto ms = parse_ome_multiscales(
      R"({"multiscales": [{"axes": [{"name": "z", "type": "space", "unit": "nanometer"}, {"name": "y", "type": "space", "unit": "millimeter"}, {"name": "x", "type": "space"}],
          "datasets": [{"path": "0", "coordinateTransformations": [{"type": "scale", "scale": [500, 0.001, 2]}]}],
          "coordinateTransformations": [{"type": "scale", "scale": [2, 1, 1]}]}]})",
      3);
  ASSERT_TRUE(ms.ok()) << ms.error().message;
  EXPECT_EQ(ms->levels[0].scale, (std::vector<double>{1000, 0.001, 2}));
  EXPECT_DOUBLE_EQ(*ms->axes[0].um_per_unit, 1e-3);
  EXPECT_DOUBLE_EQ(*ms->axes[1].um_per_unit, 1e3);
}

// Each bad store is an error with a message that names the problem and never the folder.
void expect_error(const std::filesystem::path& path, core::ErrorCode code, const std::string& needle, int t = 0) {
  auto d = open_dataset(path.string());
  core::Error error;
  if (d.ok()) {
    auto tp = d.value()->timepoint(t);
    ASSERT_FALSE(tp.ok()) << "expected an error mentioning " << needle;
    error = tp.error();
  } else {
    error = d.error();
  }
  EXPECT_EQ(error.code, code) << error.message;
  EXPECT_NE(error.message.find(needle), std::string::npos) << error.message;
  EXPECT_EQ(error.message.find(path.parent_path().string()), std::string::npos) << error.message;
}

TEST(OmeZarr, BadInputGivesClearErrors) {
  TempDir dir;
  // Truncated chunks, for each codec.
  for (const char* compressor : {"blosc", "zstd", "gzip", "raw"}) {
    const auto p = dir / (std::string("trunc_") + compressor + ".zarr");
    test::write_ome_zarr(p, small_5d(compressor), 1, {1.0, 1.0, 1.0});
    const std::string chunk = test::read_bytes(p / "0" / "0.0.0.0.0");
    test::write_bytes(p / "0" / "0.0.0.0.0", chunk.substr(0, chunk.size() / 2));
    expect_error(p, core::ErrorCode::kCorruptData, "chunk 0.0.0.0.0");
  }
  // A chunk holding a different number of voxels than declared.
  {
    const auto p = dir / "size.zarr";
    test::write_ome_zarr(p, small_5d("zstd"), 1, {1.0, 1.0, 1.0});
    test::write_bytes(p / "0" / "1.1.0.0.0", test::compress_chunk("zstd", std::string(10, 'x'), 2));
    expect_error(p, core::ErrorCode::kCorruptData, "expected 48", 1);
  }
  // An unknown compressor, dtype, order, filters, zarr v3.
  {
    const auto p = dir / "lz4.zarr";
    test::write_ome_zarr(p, small_5d("lz4"), 1, {1.0, 1.0, 1.0});
    expect_error(p, core::ErrorCode::kUnsupported, "compressor \"lz4\"");
  }
  for (const auto& [from, to, needle] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"\"<u2\"", "\"<i8\"", "dtype \"<i8\""},
           {"\"order\": \"C\"", "\"order\": \"F\"", "order \"F\""},
           {"\"filters\": null", "\"filters\": [{\"id\": \"delta\"}]", "filters"},
           {"\"zarr_format\": 2", "\"zarr_format\": 3", "zarr_format 2"}}) {
    const auto p = dir / ("meta_" + std::to_string(std::hash<std::string>{}(to)) + ".zarr");
    test::write_ome_zarr(p, small_5d("raw"), 1, {1.0, 1.0, 1.0});
    std::string zarray = test::read_bytes(p / "0" / ".zarray");
    zarray.replace(zarray.find(from), from.size(), to);
    test::write_bytes(p / "0" / ".zarray", zarray);
    expect_error(p, core::ErrorCode::kUnsupported, needle);
  }
  // Malformed JSON, shapes that disagree, a dataset path leaving the group, a missing level.
  {
    const auto p = dir / "json.zarr";
    test::write_ome_zarr(p, small_5d("raw"), 1, {1.0, 1.0, 1.0});
    test::write_bytes(p / "0" / ".zarray", "{\"zarr_format\": 2, \"shape\": [1, 2");
    expect_error(p, core::ErrorCode::kCorruptData, "not valid JSON");
    test::write_bytes(p / "0" / ".zarray", R"({"zarr_format": 2, "shape": [2, 2, 5, 7, 9], "chunks": [1, 1, 2], "dtype": "<u2", "compressor": null})");
    expect_error(p, core::ErrorCode::kCorruptData, "\"chunks\" has 3");
    test::write_bytes(p / "0" / ".zarray", R"({"zarr_format": 2, "shape": [2, 2, 5, -7, 9], "chunks": [1, 1, 2, 3, 4], "dtype": "<u2", "compressor": null})");
    expect_error(p, core::ErrorCode::kCorruptData, "must be positive");
  }
  {
    const auto p = dir / "escape.zarr";
    test::write_ome_zarr(p, small_5d("raw"), 1, {1.0, 1.0, 1.0});
    std::string attrs = test::read_bytes(p / ".zattrs");
    attrs.replace(attrs.find("\"path\": \"0\""), 11, "\"path\": \"../0\"");
    test::write_bytes(p / ".zattrs", attrs);
    expect_error(p, core::ErrorCode::kCorruptData, "leaves the group");
  }
  {
    const auto p = dir / "nolevel.zarr";
    test::write_ome_zarr(p, small_5d("raw"), 2, {1.0, 1.0, 1.0});
    std::filesystem::remove_all(p / "1");
    expect_error(p, core::ErrorCode::kNotFound, "array \"1\": .zarray is missing");
  }
  {
    const auto p = dir / "notome.zarr";
    std::filesystem::create_directories(p);
    test::write_bytes(p / ".zattrs", "{\"something\": 1}");
    expect_error(p, core::ErrorCode::kCorruptData, "no \"multiscales\"");
  }
}

TEST(ZarrCodec, DecodeRefusesWrongSizes) {
  const std::string raw(64, 'a');
  std::vector<std::byte> out(32);
  for (const char* c : {"blosc", "zstd", "zlib"}) {
    const std::string packed = test::compress_chunk(c, raw, 1);
    const auto kind = std::string(c) == "blosc" ? ZarrCompressor::kBlosc
                      : std::string(c) == "zstd" ? ZarrCompressor::kZstd
                                                 : ZarrCompressor::kZlib;
    auto s = decode_zarr_chunk(kind, std::as_bytes(std::span(packed)), out);
    EXPECT_FALSE(s.ok()) << c;
    std::vector<std::byte> exact(64);
    EXPECT_TRUE(decode_zarr_chunk(kind, std::as_bytes(std::span(packed)), exact).ok()) << c;
  }
}

}  // namespace
}  // namespace fluocast::io
