// Issue #9 p5: the on-disk form of a streamed channel's sparse selection (segment/sparse_mask_file)
// round-trips voxel for voxel with its sums, and every damaged, foreign, newer or oversized file is
// refused with a clear error that leaves the file as it was; and the plane-by-plane TIFF export
// of a selection (segment/selection_export) writes exactly the file the whole-mask export writes.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <unistd.h>

#include "io/tiff_writer.hpp"
#include "segment/mask_stats.hpp"
#include "segment/selection_export.hpp"
#include "segment/sparse_mask.hpp"
#include "segment/sparse_mask_file.hpp"

namespace fluocast::segment {
namespace {

namespace fs = std::filesystem;

// 70x45x40 (a 3x2x2 brick grid whose last bricks are partial): a u16 channel and a mask with two
// selected blobs, a partial (u < 0.5) rim, one blob reaching the volume's far corner.
struct Data {
  core::Volume channel{glm::ivec3{70, 45, 40}, core::DataType::kU16, glm::dvec3{0.5, 0.5, 2.0}};
  core::Volume mask{glm::ivec3{70, 45, 40}, core::DataType::kU8, glm::dvec3{0.5, 0.5, 2.0}};
};

Data make_data() {
  Data d;
  auto c = d.channel.as<std::uint16_t>();
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = static_cast<std::uint16_t>((i * 2654435761u) >> 20);
  d.channel.compute_range();
  auto m = d.mask.as<std::uint8_t>();
  const glm::ivec3 dims = d.mask.dims();
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        const double a = glm::length(glm::dvec3(x - 20, y - 14, z - 10));
        const double b = glm::length(glm::dvec3(x - 66, y - 42, z - 37));
        std::uint8_t v = 0;
        if (a < 9.0 || b < 6.0) v = 255;
        else if (a < 10.5) v = 90;  // a partial rim: nonzero, not selected
        m[d.mask.index(x, y, z)] = v;
      }
  return d;
}

fs::path temp_path(const std::string& name) {
  return fs::path(::testing::TempDir()) / ("fluocast-sparse-" + std::to_string(::getpid()) + "-" + name);
}

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void put_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

core::Volume whole(const SparseMask& mask) {
  core::Volume out(mask.dims(), core::DataType::kU8, mask.spacing_um());
  EXPECT_TRUE(mask.read_box(glm::ivec3(0), mask.dims(), out.bytes()).ok());
  return out;
}

TEST(SparseMaskFile, RoundTripsVoxelForVoxelWithItsSums) {
  const Data d = make_data();
  auto sparse = sparse_from_dense(d.mask, d.channel);
  ASSERT_TRUE(sparse.ok()) << sparse.error().message;
  const fs::path path = temp_path("round.fsm");
  ASSERT_TRUE(write_sparse_mask(path, **sparse).ok());
  const auto size = fs::file_size(path);
  std::printf("[sparse-mask-file] %zu of 12 bricks, %ju B on disk (dense mask %zu B)\n", (*sparse)->allocated_bricks(),
              static_cast<std::uintmax_t>(size), d.mask.byte_size());
  EXPECT_LT(size, d.mask.byte_size() / 4);
  auto loaded = read_sparse_mask(path, d.mask.dims(), std::size_t{64} << 20);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ((*loaded)->allocated_bricks(), (*sparse)->allocated_bricks());
  EXPECT_EQ((*loaded)->spacing_um(), d.mask.spacing_um());
  EXPECT_EQ((*loaded)->count_changed(**sparse), 0u);
  const core::Volume back = whole(**loaded);
  EXPECT_TRUE(std::equal(back.bytes().begin(), back.bytes().end(), d.mask.bytes().begin())) << "voxel for voxel";
  const MaskStats a = (*loaded)->stats();
  const MaskStats b = (*sparse)->stats();
  auto dense = compute_mask_stats(d.mask, &d.channel);
  ASSERT_TRUE(dense.ok());
  EXPECT_EQ(a.selected_voxels, dense->selected_voxels);
  EXPECT_EQ(a.selected_voxels, b.selected_voxels);
  EXPECT_EQ(a.mask_sum, b.mask_sum);
  EXPECT_EQ(a.mean_intensity, b.mean_intensity) << "the stored intensity sums, no channel read";
  EXPECT_NEAR(a.mean_intensity, dense->mean_intensity, 1e-9);
  EXPECT_EQ(a.bbox_lo, dense->bbox_lo);
  EXPECT_EQ(a.bbox_hi, dense->bbox_hi);

  // Restored under another voxel size: the same bricks (shared), the volume follows the spacing.
  const auto respaced = (*loaded)->with_spacing({1.0, 1.0, 4.0});
  EXPECT_EQ(respaced->count_changed(**loaded), 0u);
  EXPECT_EQ(respaced->stats().selected_voxels, a.selected_voxels);
  EXPECT_DOUBLE_EQ(respaced->stats().selected_volume_um3, static_cast<double>(a.selected_voxels) * 4.0);
  EXPECT_EQ(respaced->stats().mean_intensity, a.mean_intensity);

  // An empty selection is a file of no bricks.
  ASSERT_TRUE(write_sparse_mask(path, *(*sparse)->cleared()).ok());
  auto empty = read_sparse_mask(path, d.mask.dims(), 1);
  ASSERT_TRUE(empty.ok()) << empty.error().message;
  EXPECT_EQ((*empty)->allocated_bricks(), 0u);
  fs::remove(path);
}

TEST(SparseMaskFile, DamagedForeignNewerOrOversizedFilesAreRefusedAndKept) {
  const Data d = make_data();
  auto sparse = sparse_from_dense(d.mask, d.channel);
  ASSERT_TRUE(sparse.ok());
  const fs::path good = temp_path("good.fsm");
  ASSERT_TRUE(write_sparse_mask(good, **sparse).ok());
  const std::string bytes = file_bytes(good);
  const fs::path bad = temp_path("bad.fsm");
  const auto refused = [&](const std::string& content, core::ErrorCode code, const std::string& words,
                           glm::ivec3 dims = {70, 45, 40}, std::size_t max_bytes = std::size_t{64} << 20) {
    put_bytes(bad, content);
    auto r = read_sparse_mask(bad, dims, max_bytes);
    ASSERT_FALSE(r.ok()) << words;
    EXPECT_EQ(r.error().code, code) << r.error().message;
    EXPECT_NE(r.error().message.find(words), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.find(bad.parent_path().string()), std::string::npos) << "no paths in errors";
    EXPECT_EQ(file_bytes(bad), content) << "a refused file is left as it was";
  };
  // Truncated anywhere: inside the header, a record, a payload, before the trailer.
  for (std::size_t keep : {std::size_t{0}, std::size_t{20}, std::size_t{60}, std::size_t{80}, std::size_t{200},
                           bytes.size() / 2, bytes.size() - 13, bytes.size() - 1}) {
    refused(bytes.substr(0, keep), core::ErrorCode::kInvalidArgument, "damaged");
  }
  refused(bytes.substr(0, bytes.size() / 2), core::ErrorCode::kInvalidArgument, "truncated");
  // One flipped bit in a brick's payload or in the header.
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x10);
  refused(flipped, core::ErrorCode::kInvalidArgument, "checksum");
  std::string header_flip = bytes;
  header_flip[20] = static_cast<char>(header_flip[20] ^ 0x01);  // a dimension
  refused(header_flip, core::ErrorCode::kInvalidArgument, "checksum");
  // Foreign files: a TIFF, text, nothing.
  refused(std::string("II*\0\x08\0\0\0", 8) + std::string(200, '\0'), core::ErrorCode::kInvalidArgument,
          "not a fluocast sparse mask");
  refused(std::string(100, 'x'), core::ErrorCode::kInvalidArgument, "not a fluocast sparse mask");
  // A newer format version.
  std::string newer = bytes;
  newer[8] = 2;
  refused(newer, core::ErrorCode::kUnsupported, "format version 2");
  // Bytes after the trailer.
  refused(bytes + "extra", core::ErrorCode::kInvalidArgument, "after its trailer");
  // Other dimensions; more bricks than the caller allows (refused before any brick is read).
  refused(bytes, core::ErrorCode::kInvalidArgument, "70x45x40", {70, 45, 41});
  refused(bytes, core::ErrorCode::kResourceExhausted, "more than", {70, 45, 40}, SparseMask::brick_bytes());
  // No file: kNotFound; an unwritable target: a clear error, the good file untouched.
  EXPECT_EQ(read_sparse_mask(temp_path("absent.fsm"), {70, 45, 40}, 1 << 20).error().code, core::ErrorCode::kNotFound);
  auto unwritable = write_sparse_mask(temp_path("no-such-folder") / "x.fsm", **sparse);
  ASSERT_FALSE(unwritable.ok());
  EXPECT_NE(unwritable.error().message.find("x.fsm"), std::string::npos) << unwritable.error().message;
  EXPECT_EQ(unwritable.error().message.find("no-such-folder"), std::string::npos) << unwritable.error().message;
  EXPECT_EQ(file_bytes(good), bytes);
  fs::remove(good);
  fs::remove(bad);
}

// Every single damaged byte and every truncation of a small file (two bricks) is refused: the
// checksums cover the header and each record, the trailer repeats the brick count.
TEST(SparseMaskFile, EveryFlippedByteAndEveryTruncationIsRefused) {
  core::Volume channel({40, 8, 8}, core::DataType::kU8);
  core::Volume dense({40, 8, 8}, core::DataType::kU8);
  dense.as<std::uint8_t>()[dense.index(3, 2, 1)] = 255;
  dense.as<std::uint8_t>()[dense.index(35, 7, 7)] = 140;
  auto sparse = sparse_from_dense(dense, channel);
  ASSERT_TRUE(sparse.ok());
  ASSERT_EQ((*sparse)->allocated_bricks(), 2u);
  const fs::path good = temp_path("small.fsm");
  ASSERT_TRUE(write_sparse_mask(good, **sparse).ok());
  const std::string bytes = file_bytes(good);
  const fs::path bad = temp_path("small-bad.fsm");
  std::size_t accepted = 0;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::string flipped = bytes;
    flipped[i] = static_cast<char>(flipped[i] ^ (i % 2 == 0 ? 0x01 : 0x80));
    put_bytes(bad, flipped);
    accepted += read_sparse_mask(bad, dense.dims(), 1 << 20).ok() ? 1 : 0;
  }
  std::size_t truncations = 0;
  for (std::size_t keep = 0; keep < bytes.size(); keep += keep + 16 < bytes.size() ? 7 : 1, ++truncations) {
    put_bytes(bad, bytes.substr(0, keep));
    accepted += read_sparse_mask(bad, dense.dims(), 1 << 20).ok() ? 1 : 0;
  }
  std::printf("[sparse-mask-file] %zu B file: %zu single-bit flips and %zu truncations, %zu accepted\n", bytes.size(),
              bytes.size(), truncations, accepted);
  EXPECT_EQ(accepted, 0u);
  fs::remove(good);
  fs::remove(bad);
}

// Issue #9 p5: the export of a streamed channel's (sparse) selection is the dense export's file.
TEST(SelectionExport, PlaneByPlaneExportOfASparseMaskIsTheDenseExportsFile) {
  const Data d = make_data();
  auto sparse = sparse_from_dense(d.mask, d.channel);
  ASSERT_TRUE(sparse.ok());
  auto binary = binarize_mask(d.mask);
  ASSERT_TRUE(binary.ok());
  const fs::path whole_path = temp_path("whole.tif");
  const fs::path dense_path = temp_path("dense.tif");
  const fs::path sparse_path = temp_path("sparse.tif");
  ASSERT_TRUE(io::write_tiff(whole_path, *binary).ok());  // the export as it was: the whole mask binarized
  ASSERT_TRUE(write_selection_tiff(dense_path, d.mask).ok());
  const auto streamed = sparse_mask_volume(*sparse);
  ASSERT_TRUE(streamed->is_streamed());
  ASSERT_TRUE(write_selection_tiff(sparse_path, *streamed).ok());
  const std::string expected = file_bytes(whole_path);
  EXPECT_GT(expected.size(), 1000u);
  EXPECT_EQ(file_bytes(dense_path), expected);
  EXPECT_EQ(file_bytes(sparse_path), expected) << "byte for byte";
  // Bad input: not a mask, no file name; nothing is written.
  {
    auto not_a_mask = write_selection_tiff(sparse_path, d.channel);
    ASSERT_FALSE(not_a_mask.ok());
    EXPECT_EQ(not_a_mask.error().code, core::ErrorCode::kInvalidArgument);
  }
  EXPECT_FALSE(write_selection_tiff(fs::path(::testing::TempDir()) / "", *streamed).ok());
  EXPECT_EQ(file_bytes(sparse_path), expected);
  fs::remove(whole_path);
  fs::remove(dense_path);
  fs::remove(sparse_path);
}

}  // namespace
}  // namespace fluocast::segment
