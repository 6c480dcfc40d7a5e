// Loading progress and cancel (issue #7 point 3): every reader counts the first timepoint's bytes
// up to exactly the whole, reports at most once per interval, and stops with kCancelled between
// planes or chunks once cancelled; a cancelled open keeps nothing, and the store opens the same
// file again afterwards.
#include "io/read_progress.hpp"

#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "deflate_bytes.hpp"
#include "io/dataset_store.hpp"
#include "io/open_dataset.hpp"
#include "tiff_writer.hpp"
#include "zarr_writer.hpp"

namespace fluocast::io {
namespace {

using namespace std::chrono_literals;
using test::TempDir;

// Level 1: these volumes are large enough for the compression level to cost test time.
std::string gzip(const std::string& raw) { return test::deflate_bytes(raw, test::DeflateWrapper::kGzip, 1); }

// Fractions reported during a read (on the reading thread, so no lock is needed here).
struct Recorder {
  std::vector<double> fractions;
  ReadProgress progress{[this](double f) { fractions.push_back(f); }, 0ms};
};

void expect_increasing_to_one(const std::vector<double>& fractions) {
  ASSERT_GE(fractions.size(), 2u);
  for (std::size_t i = 1; i < fractions.size(); ++i) EXPECT_GE(fractions[i], fractions[i - 1]) << i;
  EXPECT_LT(fractions.front(), 1.0);
  EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
}

TEST(ReadProgress, CountsThrottlesAndCancels) {
  int reports = 0;
  ReadProgress slow([&](double) { ++reports; }, std::chrono::milliseconds(60 * 60 * 1000));
  slow.expect(100);
  for (int i = 0; i < 50; ++i) EXPECT_TRUE(slow.advance(2).ok());
  EXPECT_EQ(reports, 1) << "only the first advance reports within the interval";
  EXPECT_DOUBLE_EQ(slow.fraction(), 1.0);

  ReadProgress paced([&](double) { ++reports; }, 20ms);
  paced.expect(10);
  reports = 0;
  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - start < 200ms) {
    (void)paced.advance(0);
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_GE(reports, 3);
  EXPECT_LE(reports, 11) << "at most one report per 20 ms";

  ReadProgress token;
  EXPECT_DOUBLE_EQ(token.fraction(), 0.0);  // nothing expected yet
  EXPECT_TRUE(token.check().ok());
  token.cancel();
  EXPECT_TRUE(token.cancelled());
  auto status = token.advance(1);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.error().code, core::ErrorCode::kCancelled);
  EXPECT_EQ(check_cancelled(&token).error().code, core::ErrorCode::kCancelled);
  EXPECT_TRUE(check_cancelled(nullptr).ok());
  EXPECT_TRUE(advance_bytes(nullptr, 5).ok());
}

// A TIFF stack of `pages` 64x48 u16 planes.
std::string write_stack(const TempDir& dir, int pages) {
  test::TiffSpec spec;
  spec.width = 64;
  spec.height = 48;
  spec.pages = pages;
  spec.compression = COMPRESSION_ADOBE_DEFLATE;
  const auto path = dir / "stack.tif";
  test::write_tiff(path, spec);
  return path.string();
}

TEST(ReadProgress, TiffCountsEveryPageAndStopsWhenCancelled) {
  TempDir dir;
  const std::string path = write_stack(dir, 40);
  Recorder all;
  auto opened = open_dataset(path, {}, &all.progress);
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  expect_increasing_to_one(all.fractions);
  EXPECT_EQ(all.fractions.size(), 40u) << "one report per page at a zero interval";
  // Same voxels as a read without a token.
  auto plain = open_dataset(path);
  ASSERT_TRUE(plain.ok());
  auto a = (*opened)->timepoint(0), b = (*plain)->timepoint(0);
  ASSERT_TRUE(a.ok() && b.ok());
  const auto bytes_a = a.value()->channels[0]->bytes(), bytes_b = b.value()->channels[0]->bytes();
  EXPECT_TRUE(std::equal(bytes_a.begin(), bytes_a.end(), bytes_b.begin(), bytes_b.end()));

  // Cancelled from within the third report (as a session's cancel lands mid-read).
  std::vector<double> seen;
  ReadProgress* token = nullptr;
  ReadProgress cancelling([&](double f) {
    seen.push_back(f);
    if (seen.size() == 3) token->cancel();
  }, 0ms);
  token = &cancelling;
  auto cancelled = open_dataset(path, {}, &cancelling);
  ASSERT_FALSE(cancelled.ok());
  EXPECT_EQ(cancelled.error().code, core::ErrorCode::kCancelled);
  EXPECT_EQ(seen.size(), 3u) << "the read stopped at the page after the cancel";
  EXPECT_LT(cancelling.fraction(), 0.2);

  // Cancelled before it starts: nothing is read.
  ReadProgress early;
  early.cancel();
  auto refused = open_dataset(path, {}, &early);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, core::ErrorCode::kCancelled);
  EXPECT_DOUBLE_EQ(early.fraction(), 0.0);
}

TEST(ReadProgress, PyramidLevelsCountToo) {
  TempDir dir;
  test::TiffSpec spec;
  spec.width = 32;
  spec.height = 32;
  spec.pages = 4;
  spec.sub_ifd_levels = 2;
  spec.description =
      R"(<?xml version="1.0"?><OME xmlns="http://www.openmicroscopy.org/Schemas/OME/2016-06"><Image ID="Image:0"><Pixels ID="Pixels:0" DimensionOrder="XYZCT" Type="uint16" SizeX="32" SizeY="32" SizeZ="4" SizeC="1" SizeT="1"><TiffData/></Pixels></Image></OME>)";
  test::write_tiff(dir / "pyramid.ome.tif", spec);
  Recorder r;
  auto opened = open_dataset((dir / "pyramid.ome.tif").string(), {}, &r.progress);
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  auto tp = (*opened)->timepoint(0);
  ASSERT_TRUE(tp.ok());
  ASSERT_EQ(tp.value()->levels.size(), 2u) << "the fixture is a pyramid";
  expect_increasing_to_one(r.fractions);
  EXPECT_EQ(r.fractions.size(), 12u);  // 4 pages at each of 3 resolutions
}

TEST(ReadProgress, NrrdRawAndGzipReadInPieces) {
  TempDir dir;
  // 256 x 256 x 160 u8 = 10 MiB: three pieces of at most 4 MiB.
  std::string raw(256 * 256 * 160, '\0');
  for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<char>((i * 7 + i / 4096) & 255);
  const std::string header = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 256 256 160\n";
  test::write_bytes(dir / "raw.nrrd", header + "encoding: raw\n\n" + raw);
  test::write_bytes(dir / "gz.nrrd", header + "encoding: gzip\n\n" + gzip(raw));
  for (const char* name : {"raw.nrrd", "gz.nrrd"}) {
    SCOPED_TRACE(name);
    Recorder r;
    auto opened = open_dataset((dir / name).string(), {}, &r.progress);
    ASSERT_TRUE(opened.ok()) << opened.error().message;
    expect_increasing_to_one(r.fractions);
    EXPECT_EQ(r.fractions.size(), 3u);

    ReadProgress* token = nullptr;
    int reports = 0;
    ReadProgress cancelling([&](double) {
      if (++reports == 1) token->cancel();
    }, 0ms);
    token = &cancelling;
    auto cancelled = open_dataset((dir / name).string(), {}, &cancelling);
    ASSERT_FALSE(cancelled.ok());
    EXPECT_EQ(cancelled.error().code, core::ErrorCode::kCancelled);
    EXPECT_EQ(reports, 1);
  }
}

TEST(ReadProgress, ZarrCountsLayersOfChunksOnEveryLevel) {
  TempDir dir;
  test::ZarrSpec spec;
  spec.shape = {1, 2, 16, 32, 32};
  spec.chunks = {1, 1, 4, 16, 16};
  spec.compressor = "zlib";
  spec.value = [](const std::vector<std::int64_t>& i) { return static_cast<double>((i[1] * 50 + i[2] * 3 + i[3] + i[4]) % 200); };
  test::write_ome_zarr(dir / "image.zarr", spec, 2, {1.0, 0.5, 0.5}, false);
  Recorder r;
  auto opened = open_dataset((dir / "image.zarr").string(), {}, &r.progress);
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  expect_increasing_to_one(r.fractions);
  // 2 channels x (4 layers at level 0 + 4 at level 1).
  EXPECT_EQ(r.fractions.size(), 16u);

  ReadProgress* token = nullptr;
  int reports = 0;
  ReadProgress cancelling([&](double) {
    if (++reports == 2) token->cancel();
  }, 0ms);
  token = &cancelling;
  auto cancelled = open_dataset((dir / "image.zarr").string(), {}, &cancelling);
  ASSERT_FALSE(cancelled.ok());
  EXPECT_EQ(cancelled.error().code, core::ErrorCode::kCancelled);
  EXPECT_EQ(reports, 2);
}

TEST(ReadProgress, FolderTimeSeriesReportsThroughItsFirstFile) {
  TempDir dir;
  std::filesystem::create_directories(dir / "series");
  test::TiffSpec spec;
  spec.width = 16;
  spec.height = 16;
  spec.pages = 5;
  for (int t = 0; t < 3; ++t) test::write_tiff(dir / "series" / ("cells_T" + std::to_string(t) + ".tif"), spec);
  Recorder r;
  auto opened = open_dataset((dir / "series").string(), {}, &r.progress);
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  EXPECT_EQ((*opened)->info().timepoint_count, 3);
  expect_increasing_to_one(r.fractions);
  EXPECT_EQ(r.fractions.size(), 5u) << "only timepoint 0 is read while opening";
}

TEST(ReadProgress, StoreKeepsNothingOfACancelledOpenAndOpensAgain) {
  TempDir dir;
  const std::string path = write_stack(dir, 12);
  DatasetStore store;
  ReadProgress cancelled;
  cancelled.cancel();
  auto refused = store.open(path, &cancelled);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, core::ErrorCode::kCancelled);
  EXPECT_EQ(store.stats().open_datasets, 0u);
  EXPECT_EQ(store.stats().cached_timepoints, 0u);

  Recorder r;
  auto opened = store.open(path, &r.progress);
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  expect_increasing_to_one(r.fractions);
  EXPECT_EQ(store.stats().open_datasets, 1u);
  // Already open: no read, no report, even with a cancelled token.
  auto again = store.open(path, &cancelled);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->get(), opened->get());
}

}  // namespace
}  // namespace fluocast::io
