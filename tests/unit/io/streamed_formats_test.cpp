// Streaming (issue #9 p3) for raw NRRD, section folders and Olympus OIF/OIB: a timepoint over
// OpenOptions::stream_above_bytes opens as streamed channels whose boxes equal the whole read,
// box by box; a file truncated after the open is a clear error naming no path; gzip NRRD over
// the bound is refused with a clear error (it cannot be read in parts).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <vector>

#include <glm/common.hpp>

#include "core/level_chain.hpp"
#include "core/value_range_grid.hpp"
#include "io/open_dataset.hpp"
#include "deflate_bytes.hpp"
#include "olympus_writer.hpp"
#include "tiff_writer.hpp"

namespace fluocast::io {
namespace {

using test::TempDir;

constexpr glm::ivec3 kDims{64, 48, 40};

// Value of voxel (x, y, z) of channel c at timepoint t (fits u8 when `small`).
int voxel(int x, int y, int z, int c, int t, bool small) {
  const int v = x * 3 + y * 5 + z * 7 + c * 40 + t * 90;
  return small ? v % 251 : v * 13 + 1;
}

// Samples in file order: t, then planar channels, then z, y, x (interleaved: x then c).
std::string nrrd_samples(int channels, int timepoints, bool interleaved, bool u8, bool big_endian) {
  std::string out;
  const auto put = [&](int v) {
    if (u8) {
      out += static_cast<char>(v);
    } else if (big_endian) {
      out += static_cast<char>(v >> 8);
      out += static_cast<char>(v & 255);
    } else {
      out += static_cast<char>(v & 255);
      out += static_cast<char>(v >> 8);
    }
  };
  for (int t = 0; t < timepoints; ++t) {
    for (int cp = 0; cp < (interleaved ? 1 : channels); ++cp)
      for (int z = 0; z < kDims.z; ++z)
        for (int y = 0; y < kDims.y; ++y)
          for (int x = 0; x < kDims.x; ++x)
            for (int ci = 0; ci < (interleaved ? channels : 1); ++ci) put(voxel(x, y, z, interleaved ? ci : cp, t, u8));
  }
  return out;
}

OpenOptions streaming() {
  OpenOptions options;
  options.stream_above_bytes = 4096;  // every timepoint here is larger
  return options;
}

// Every box of a grid of odd-sized boxes (brick-like, clipped at the edges) read through the
// streamed channel equals the same box of the whole read.
void expect_same_boxes(const core::Volume& streamed, const core::Volume& whole) {
  ASSERT_TRUE(streamed.is_streamed());
  ASSERT_FALSE(whole.is_streamed());
  ASSERT_EQ(streamed.dims(), whole.dims());
  EXPECT_EQ(streamed.max_value(), whole.max_value());
  EXPECT_EQ(streamed.min_value(), whole.min_value());
  const glm::ivec3 step{23, 17, 11};
  const std::size_t bpv = core::bytes_per_voxel(whole.type());
  std::vector<std::byte> a, b;
  int boxes = 0;
  for (int z = 0; z < whole.dims().z; z += step.z)
    for (int y = 0; y < whole.dims().y; y += step.y)
      for (int x = 0; x < whole.dims().x; x += step.x) {
        // An apron like a brick's: one voxel beyond the core where the volume allows.
        const glm::ivec3 lo = glm::max(glm::ivec3(x, y, z) - 1, glm::ivec3(0));
        const glm::ivec3 hi = glm::min(glm::ivec3(x, y, z) + step + 1, whole.dims());
        const glm::ivec3 size = hi - lo;
        const std::size_t bytes = static_cast<std::size_t>(size.x) * size.y * size.z * bpv;
        a.assign(bytes, std::byte{0});
        b.assign(bytes, std::byte{0xff});
        ASSERT_TRUE(streamed.read_box(lo, size, a).ok());
        ASSERT_TRUE(whole.read_box(lo, size, b).ok());
        ASSERT_EQ(a, b) << "box at " << lo.x << "," << lo.y << "," << lo.z;
        ++boxes;
      }
  EXPECT_GT(boxes, 20);
  // Narrow boxes (rows far apart in the file: read row by row).
  for (const glm::ivec3 lo : {glm::ivec3(0, 0, 0), glm::ivec3(61, 40, 30), glm::ivec3(17, 3, 9)}) {
    const glm::ivec3 size{3, 5, 4};
    const std::size_t bytes = 3 * 5 * 4 * bpv;
    a.assign(bytes, std::byte{0});
    b.assign(bytes, std::byte{0xff});
    ASSERT_TRUE(streamed.read_box(lo, size, a).ok());
    ASSERT_TRUE(whole.read_box(lo, size, b).ok());
    ASSERT_EQ(a, b) << "narrow box at " << lo.x << "," << lo.y << "," << lo.z;
  }
}

// `inflate_dir`: where a gzip file is inflated to be streamed.
void expect_streamed_equals_whole(const std::filesystem::path& path, const std::filesystem::path& inflate_dir = {}) {
  auto whole = open_dataset(path.string());
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  OpenOptions streamed_options = streaming();
  streamed_options.inflate_cache_dir = inflate_dir;
  auto streamed = open_dataset(path.string(), streamed_options);
  ASSERT_TRUE(streamed.ok()) << streamed.error().message;
  ASSERT_EQ(streamed.value()->info().dims, kDims);
  for (int t = 0; t < whole.value()->info().timepoint_count; ++t) {
    auto a = streamed.value()->timepoint(t);
    auto b = whole.value()->timepoint(t);
    ASSERT_TRUE(a.ok()) << a.error().message;
    ASSERT_TRUE(b.ok()) << b.error().message;
    ASSERT_EQ(a.value()->channels.size(), b.value()->channels.size());
    for (std::size_t c = 0; c < b.value()->channels.size(); ++c) {
      SCOPED_TRACE(path.filename().string() + " t " + std::to_string(t) + " c " + std::to_string(c));
      expect_same_boxes(*a.value()->channels[c], *b.value()->channels[c]);
      // The open pass was io::survey_source: the channel has its range grid (first frames cull).
      const core::SurveyedSource* survey = core::surveyed_source(*a.value()->channels[c]);
      ASSERT_NE(survey, nullptr);
      ASSERT_NE(survey->ranges(), nullptr);
      double lo = 0.0, hi = 0.0;
      ASSERT_TRUE(survey->ranges()->range(lo, hi));
      EXPECT_EQ(lo, b.value()->channels[c]->min_value());
      EXPECT_EQ(hi, b.value()->channels[c]->max_value());
    }
  }
  // With room for them (half of the streaming bound here), the same pass made the coarse levels,
  // equal to the box averages of the whole read.
  OpenOptions with_levels;
  with_levels.stream_above_bytes = std::size_t{200} << 10;  // each timepoint here is larger
  with_levels.inflate_cache_dir = inflate_dir;
  auto leveled = open_dataset(path.string(), with_levels);
  ASSERT_TRUE(leveled.ok()) << leveled.error().message;
  auto a = leveled.value()->timepoint(0);
  auto b = whole.value()->timepoint(0);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_TRUE(a.value()->channels.front()->is_streamed());
  const core::Volume& front = *b.value()->channels.front();
  const core::LevelChainPlan chain = core::plan_level_chain(front.dims(), front.spacing_um(), front.type(),
                                                            static_cast<int>(b.value()->channels.size()), std::size_t{100} << 10);
  ASSERT_GE(chain.first_kept, 1);
  ASSERT_EQ(a.value()->levels.size() + 1, chain.dims.size());
  int compared = 0;
  for (std::size_t c = 0; c < b.value()->channels.size(); ++c) {
    std::shared_ptr<const core::Volume> expected = b.value()->channels[c];
    for (std::size_t l = 1; l < chain.dims.size(); ++l) {
      expected = core::downsample_volume(*expected, chain.factors[l]);
      const auto& level = a.value()->levels[l - 1];
      if (static_cast<int>(l) < chain.first_kept) {
        EXPECT_TRUE(level.empty()) << "level " << l << " is over the bound";
        continue;
      }
      ASSERT_EQ(level.size(), b.value()->channels.size());
      const core::Volume& made = *level[c];
      ASSERT_EQ(made.dims(), expected->dims());
      EXPECT_EQ(made.spacing_um(), expected->spacing_um());
      EXPECT_EQ(made.min_value(), expected->min_value());
      EXPECT_EQ(made.max_value(), expected->max_value());
      EXPECT_EQ(made.significant_bits(), b.value()->channels[c]->significant_bits());
      EXPECT_EQ(std::memcmp(made.bytes().data(), expected->bytes().data(), made.byte_size()), 0) << "level " << l << " channel " << c;
      ++compared;
    }
  }
  EXPECT_GT(compared, 0);
}

TEST(StreamedNrrd, RawBoxesEqualTheWholeRead) {
  TempDir dir;
  // Attached, little endian: two planar channels; two timepoints.
  test::write_bytes(dir / "planar.nrrd",
                    "NRRD0004\ntype: uint16\ndimension: 4\nsizes: 64 48 40 2\nkinds: domain domain domain list\n"
                    "encoding: raw\nendian: little\n\n" + nrrd_samples(2, 1, false, false, false));
  test::write_bytes(dir / "series.nrrd",
                    "NRRD0004\ntype: uint16\ndimension: 4\nsizes: 64 48 40 2\nkinds: domain domain domain time\n"
                    "encoding: raw\nendian: little\n\n" + nrrd_samples(1, 2, false, false, false));
  // Detached data file, big endian, one channel.
  test::write_bytes(dir / "detached.nhdr",
                    "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 64 48 40\nencoding: raw\nendian: big\n"
                    "data file: detached.raw\n\n");
  test::write_bytes(dir / "detached.raw", nrrd_samples(1, 1, false, false, true));
  // Three interleaved u8 channels (RGB), after a byte skip.
  test::write_bytes(dir / "rgb.nrrd",
                    "NRRD0004\ntype: uint8\ndimension: 4\nsizes: 3 64 48 40\nkinds: vector domain domain domain\n"
                    "encoding: raw\nbyte skip: 5\n\n" + std::string(5, 'x') + nrrd_samples(3, 1, true, true, false));
  for (const char* name : {"planar.nrrd", "series.nrrd", "detached.nhdr", "rgb.nrrd"}) expect_streamed_equals_whole(dir / name);
}

TEST(StreamedNrrd, AFileTruncatedAfterTheOpenIsAClearErrorNamingNoPath) {
  TempDir dir;
  const auto path = dir / "cut.nrrd";
  test::write_bytes(path, "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 64 48 40\nencoding: raw\n\n" +
                              nrrd_samples(1, 1, false, false, false));
  auto opened = open_dataset(path.string(), streaming());
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  auto tp = opened.value()->timepoint(0);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  const std::shared_ptr<const core::Volume> held = tp.value()->channels[0];
  const core::Volume& channel = *held;
  ASSERT_TRUE(channel.is_streamed());
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
  std::vector<std::byte> box(16 * 16 * 4 * 2);
  auto late = channel.read_box({0, 0, 30}, {16, 16, 4}, box);
  ASSERT_FALSE(late.ok());
  EXPECT_EQ(late.error().code, core::ErrorCode::kCorruptData);
  EXPECT_NE(late.error().message.find("cut.nrrd: the data is truncated"), std::string::npos) << late.error().message;
  EXPECT_EQ(late.error().message.find(dir.path().string()), std::string::npos) << "no paths in errors";
  EXPECT_TRUE(channel.read_box({0, 0, 0}, {16, 16, 4}, box).ok()) << "what is still there reads";
  // A new open (its size check, else its range pass) is refused as clearly.
  auto reopened = open_dataset(path.string(), streaming());
  ASSERT_FALSE(reopened.ok());
  EXPECT_NE(reopened.error().message.find("truncated"), std::string::npos) << reopened.error().message;
}

TEST(StreamedNrrd, GzipOverTheBudgetIsRefusedClearlyAndReadWholeUnder) {
  TempDir dir;
  const auto path = dir / "packed.nrrd";
  // Compressed samples are not needed to refuse: the header says gzip.
  test::write_bytes(path, "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 64 48 40\nencoding: gzip\n\nnot really gzip");
  auto refused = open_dataset(path.string(), streaming());
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, core::ErrorCode::kResourceExhausted);
  const std::string& m = refused.error().message;
  EXPECT_NE(m.find("packed.nrrd"), std::string::npos) << m;
  EXPECT_NE(m.find("gzip"), std::string::npos) << m;
  EXPECT_NE(m.find("host memory budget"), std::string::npos) << m;
  EXPECT_NE(m.find("--cache-mb"), std::string::npos) << m;
  EXPECT_EQ(m.find(dir.path().string()), std::string::npos) << "no paths in errors";
  OpenOptions roomy;
  roomy.stream_above_bytes = std::size_t{1} << 20;  // the 240 KiB timepoint fits: read whole as before
  auto whole = open_dataset(path.string(), roomy);
  ASSERT_FALSE(whole.ok());
  EXPECT_EQ(whole.error().message.find("host memory budget"), std::string::npos) << "a gzip error, not the budget";
}

std::vector<std::filesystem::path> files_in(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) out.push_back(e.path());
  return out;
}

// Written again (the atomic writer renames a new file over the name) means a new inode.
ino_t inode_of(const std::filesystem::path& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? st.st_ino : 0;
}

TEST(StreamedNrrd, GzipOverTheBudgetIsInflatedOnceIntoACacheAndStreamed) {
  TempDir dir;
  const auto cache = dir / "cache";
  const std::string header = "NRRD0004\ntype: uint16\ndimension: 4\nsizes: 64 48 40 2\nkinds: domain domain domain list\n"
                             "encoding: gzip\nendian: big\n\n";
  const std::string raw = nrrd_samples(2, 1, false, false, true);
  test::write_bytes(dir / "packed.nrrd", header + test::deflate_bytes(raw));
  // Two timepoints, one gzip stream: timepoint 1 comes from the same cache file.
  test::write_bytes(dir / "series.nrrd",
                    "NRRD0004\ntype: uint16\ndimension: 4\nsizes: 64 48 40 2\nkinds: domain domain domain time\n"
                    "encoding: gzip\nendian: little\n\n" + test::deflate_bytes(nrrd_samples(1, 2, false, false, false)));
  expect_streamed_equals_whole(dir / "packed.nrrd", cache);
  expect_streamed_equals_whole(dir / "series.nrrd", dir / "cache-series");
  // One raw copy per source, of the inflated size.
  for (const auto& folder : {cache, dir / "cache-series"}) {
    auto cached = files_in(folder);
    ASSERT_EQ(cached.size(), 1u);
    EXPECT_EQ(cached.front().extension(), ".raw");
    EXPECT_EQ(std::filesystem::file_size(cached.front()), raw.size());
  }

  // Opened again: the copy is reused, not inflated again.
  OpenOptions options = streaming();
  options.inflate_cache_dir = cache;
  const auto copy_of_packed = [&] {
    for (const auto& f : files_in(cache)) {
      if (std::filesystem::file_size(f) == raw.size()) return f;
    }
    return std::filesystem::path();
  };
  const auto first_copy = copy_of_packed();
  ASSERT_FALSE(first_copy.empty());
  const auto written_at = std::filesystem::last_write_time(first_copy);
  const ino_t written_inode = inode_of(first_copy);
  ASSERT_TRUE(open_dataset((dir / "packed.nrrd").string(), options).ok());
  EXPECT_EQ(inode_of(first_copy), written_inode) << "the copy was reused, not written again";
  // A changed source (same size, other content and time) gets a fresh copy; the stale one goes.
  test::write_bytes(dir / "packed.nrrd", header + test::deflate_bytes(nrrd_samples(2, 1, false, false, false)));
  std::filesystem::last_write_time(dir / "packed.nrrd", written_at + std::chrono::seconds(5));
  auto changed = open_dataset((dir / "packed.nrrd").string(), options);
  ASSERT_TRUE(changed.ok()) << changed.error().message;
  EXPECT_EQ(files_in(cache).size(), 1u) << "the stale copy was replaced";
  EXPECT_FALSE(std::filesystem::exists(first_copy));
  auto whole = open_dataset((dir / "packed.nrrd").string());
  ASSERT_TRUE(whole.ok());
  expect_same_boxes(*changed.value()->timepoint(0).value()->channels[1], *whole.value()->timepoint(0).value()->channels[1]);

  // A truncated and a corrupt stream: clear errors naming the file, not its folder; no copy left.
  const std::string packed = test::deflate_bytes(raw);
  std::string corrupt = packed;
  for (std::size_t i = corrupt.size() / 3; i < corrupt.size() / 3 + 64; ++i) corrupt[i] = static_cast<char>(corrupt[i] ^ 0x5a);
  test::write_bytes(dir / "cut.nrrd", header + packed.substr(0, packed.size() / 2));
  test::write_bytes(dir / "bad.nrrd", header + corrupt);
  for (const char* name : {"cut.nrrd", "bad.nrrd"}) {
    SCOPED_TRACE(name);
    auto refused = open_dataset((dir / name).string(), options);
    ASSERT_FALSE(refused.ok());
    EXPECT_EQ(refused.error().code, core::ErrorCode::kCorruptData);
    const std::string& m = refused.error().message;
    EXPECT_NE(m.find(name), std::string::npos) << m;
    EXPECT_NE(m.find("gzip data"), std::string::npos) << m;
    EXPECT_EQ(m.find(dir.path().string()), std::string::npos) << "no paths in errors: " << m;
  }
  EXPECT_EQ(files_in(cache).size(), 1u) << "a failed inflation leaves no copy and no temporary file";
}

// --nrrd-cache-mb: the copies of several files stay under the cap; the least recently opened copy
// no open dataset holds makes room; a held copy is never removed (its dataset goes on reading);
// a copy over the cap, or with the cap held by open datasets, is refused with a clear error.
TEST(StreamedNrrd, TheInflateCacheStaysUnderItsCapAndNeverRemovesACopyInUse) {
  TempDir dir;
  const auto cache = dir / "cache";
  const std::string header = "NRRD0004\ntype: uint16\ndimension: 4\nsizes: 64 48 40 2\nkinds: domain domain domain list\n"
                             "encoding: gzip\nendian: little\n\n";
  const std::uint64_t copy_bytes = nrrd_samples(2, 1, false, false, false).size();
  for (int i = 0; i < 3; ++i) {
    // Different contents per file: voxel values shifted by the file's index.
    std::string samples = nrrd_samples(2, 1, false, false, false);
    for (std::size_t b = 0; b < samples.size(); b += 2) samples[b] = static_cast<char>(samples[b] + i);
    test::write_bytes(dir / ("f" + std::to_string(i) + ".nrrd"), header + test::deflate_bytes(samples));
  }
  const auto path_of = [&](int i) { return (dir / ("f" + std::to_string(i) + ".nrrd")).string(); };
  const auto whole_of = [&](int i) {
    auto whole = open_dataset(path_of(i));
    EXPECT_TRUE(whole.ok());
    return whole.value()->timepoint(0).value();
  };
  OpenOptions options = streaming();
  options.inflate_cache_dir = cache;
  options.inflate_cache_max_bytes = copy_bytes * 5 / 2;  // room for two copies
  std::filesystem::create_directories(cache);
  test::write_bytes(cache / ".partial.raw.tmp", "a writer's temporary file: neither counted nor removed");
  const auto cached_bytes = [&] {
    std::uint64_t total = 0;
    for (const auto& f : files_in(cache)) {
      if (f.extension() == ".raw") total += std::filesystem::file_size(f);
    }
    return total;
  };
  const auto copies = [&] {
    std::size_t n = 0;
    for (const auto& f : files_in(cache)) n += f.extension() == ".raw";
    return n;
  };

  // The copy an open made: the one .raw file not there before.
  std::vector<std::filesystem::path> seen;
  const auto new_copy = [&] {
    std::filesystem::path made;
    for (const auto& f : files_in(cache)) {
      if (f.extension() == ".raw" && std::find(seen.begin(), seen.end(), f) == seen.end()) made = f;
    }
    seen.push_back(made);
    return made;
  };
  const auto closed = [] {
    return core::Result<std::shared_ptr<core::Dataset>>(core::make_error(core::ErrorCode::kCancelled, "closed"));
  };

  auto held = open_dataset(path_of(0), options);  // kept open: holds its copy
  ASSERT_TRUE(held.ok()) << held.error().message;
  const auto copy0 = new_copy();
  ASSERT_TRUE(open_dataset(path_of(1), options).ok());  // closed at once
  const auto copy1 = new_copy();
  EXPECT_EQ(copies(), 2u);
  auto third = open_dataset(path_of(2), options);
  ASSERT_TRUE(third.ok()) << third.error().message;
  const auto copy2 = new_copy();
  EXPECT_EQ(copies(), 2u) << "a copy made room";
  EXPECT_FALSE(std::filesystem::exists(copy1)) << "the unheld copy of f1 went";
  EXPECT_TRUE(std::filesystem::exists(copy0)) << "the held copy of f0 stays, though older";
  EXPECT_LE(cached_bytes(), options.inflate_cache_max_bytes);
  // The held dataset reads on from its copy.
  expect_same_boxes(*held.value()->timepoint(0).value()->channels[1], *whole_of(0)->channels[1]);
  expect_same_boxes(*third.value()->timepoint(0).value()->channels[0], *whole_of(2)->channels[0]);

  // Nothing held now: the least recently opened copy goes first. Opening renews a copy's time.
  held = closed();
  third = closed();
  const auto now = std::filesystem::file_time_type::clock::now();
  std::filesystem::last_write_time(copy0, now - std::chrono::seconds(10));
  std::filesystem::last_write_time(copy2, now - std::chrono::seconds(100));
  ASSERT_TRUE(open_dataset(path_of(2), options).ok());  // f2's copy reused and renewed
  EXPECT_GT(std::filesystem::last_write_time(copy2), now - std::chrono::seconds(10));
  auto again = open_dataset(path_of(1), options);
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_FALSE(std::filesystem::exists(copy0)) << "f0's copy was opened least recently";
  EXPECT_TRUE(std::filesystem::exists(copy2));
  EXPECT_EQ(copies(), 2u);
  expect_same_boxes(*again.value()->timepoint(0).value()->channels[0], *whole_of(1)->channels[0]);

  // Both copies held: a third file finds no room and is refused; the held datasets go on.
  const ino_t copy2_inode = inode_of(copy2);
  auto other = open_dataset(path_of(2), options);
  ASSERT_TRUE(other.ok()) << other.error().message;
  EXPECT_EQ(inode_of(copy2), copy2_inode) << "reused, not written again";
  auto refused = open_dataset(path_of(0), options);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(refused.error().message.find("held by open datasets"), std::string::npos) << refused.error().message;
  EXPECT_NE(refused.error().message.find("--nrrd-cache-mb"), std::string::npos) << refused.error().message;
  EXPECT_EQ(refused.error().message.find(dir.path().string()), std::string::npos) << "no paths in errors";
  EXPECT_EQ(copies(), 2u);
  expect_same_boxes(*again.value()->timepoint(0).value()->channels[1], *whole_of(1)->channels[1]);

  // A copy larger than the whole cap is refused before anything is written.
  OpenOptions tiny = options;
  tiny.inflate_cache_max_bytes = copy_bytes / 2;
  auto too_large = open_dataset(path_of(0), tiny);
  ASSERT_FALSE(too_large.ok());
  EXPECT_EQ(too_large.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(too_large.error().message.find("larger than the NRRD cache's cap"), std::string::npos) << too_large.error().message;
  EXPECT_EQ(copies(), 2u);
  EXPECT_TRUE(std::filesystem::exists(cache / ".partial.raw.tmp"));
}

TEST(StreamedSections, AFolderOfSectionsStreamsPlaneByPlane) {
  TempDir dir;
  for (int z = 0; z < kDims.z; ++z) {
    test::TiffSpec spec;
    spec.width = kDims.x;
    spec.height = kDims.y;
    spec.pages = 1;
    spec.value = [z](int, int, int x, int y) { return voxel(x, y, z, 0, 0, false); };
    test::write_tiff(dir / ("section_" + std::to_string(z + 1) + ".tif"), spec);
  }
  auto streamed = open_dataset(dir.path().string(), streaming());
  ASSERT_TRUE(streamed.ok()) << streamed.error().message;
  EXPECT_EQ(streamed.value()->info().format, "tiff-sequence");
  expect_streamed_equals_whole(dir.path());
}

// Olympus files are one TIFF per plane (in a folder, or streams of a compound file): streamed
// plane by plane like a section folder, two channels and two timepoints each.
TEST(StreamedOlympus, OifAndOibStreamPlaneByPlane) {
  TempDir dir;
  const test::OlympusValue value = [](int c, int z, int t, int x, int y) { return voxel(x, y, z, c, t, false) % 4096; };
  test::write_oif(dir / "cell.oif", kDims, 2, 2, value);
  expect_streamed_equals_whole(dir / "cell.oif");
  test::write_bytes(dir / "cell.oib", test::make_oib(dir.path(), kDims, 2, 2, value));
  expect_streamed_equals_whole(dir / "cell.oib");
  // The layout is the one the whole read has always used: spot-check a voxel of the last plane.
  auto streamed = open_dataset((dir / "cell.oib").string(), streaming());
  ASSERT_TRUE(streamed.ok()) << streamed.error().message;
  auto tp = streamed.value()->timepoint(1);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  std::vector<std::byte> one(2);
  ASSERT_TRUE(tp.value()->channels[1]->read_box({5, 7, kDims.z - 1}, {1, 1, 1}, one).ok());
  std::uint16_t got = 0;
  std::memcpy(&got, one.data(), 2);
  EXPECT_EQ(got, value(1, kDims.z - 1, 1, 5, 7));
}

}  // namespace
}  // namespace fluocast::io
