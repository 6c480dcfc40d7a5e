// Output files of the workbench: the zip writer (read back here by a minimal central-directory
// parser, and by Python's zipfile when python3 is present), PNG stills (decoded by libpng),
// movie writers (zip of PNGs; MP4 through a stand-in ffmpeg that records its stdin), the
// one-time download store and the job table.
#include <png.h>
#include <zlib.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "fluocast/v1/fluocast.pb.h"
#include "io/zip_writer.hpp"
#include "session/download_store.hpp"
#include "session/job_table.hpp"
#include "stream/movie_writer.hpp"
#include "stream/png_encoder.hpp"

namespace fluocast {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / ("fluocast-workbench-test-" + std::to_string(::getpid()) + "-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

std::uint32_t le32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[at + i]);
  return v;
}
std::uint16_t le16(const std::string& s, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(s[at]) | (static_cast<unsigned char>(s[at + 1]) << 8));
}

// Reads every entry back through the central directory (as unzip does) and checks its CRC.
std::map<std::string, std::string> read_zip(const std::string& zip) {
  std::map<std::string, std::string> out;
  const std::size_t end = zip.size() - 22;
  EXPECT_EQ(le32(zip, end), 0x06054b50u);
  const std::uint16_t count = le16(zip, end + 10);
  std::size_t at = le32(zip, end + 16);
  EXPECT_EQ(at + le32(zip, end + 12), end) << "directory size and offset match the end record";
  for (int i = 0; i < count; ++i) {
    EXPECT_EQ(le32(zip, at), 0x02014b50u);
    const std::uint16_t method = le16(zip, at + 10);
    const std::uint32_t crc = le32(zip, at + 16);
    const std::uint32_t compressed = le32(zip, at + 20);
    const std::uint32_t size = le32(zip, at + 24);
    const std::uint16_t name_len = le16(zip, at + 28);
    const std::uint32_t local = le32(zip, at + 42);
    const std::string name = zip.substr(at + 46, name_len);
    EXPECT_EQ(le32(zip, local), 0x04034b50u);
    const std::size_t data = local + 30 + le16(zip, local + 26) + le16(zip, local + 28);
    std::string content;
    if (method == 0) {
      content = zip.substr(data, compressed);
    } else {
      EXPECT_EQ(method, 8);
      content.resize(size);
      z_stream z{};
      inflateInit2(&z, -15);
      z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(zip.data() + data));
      z.avail_in = compressed;
      z.next_out = reinterpret_cast<Bytef*>(content.data());
      z.avail_out = size;
      EXPECT_EQ(inflate(&z, Z_FINISH), Z_STREAM_END);
      inflateEnd(&z);
    }
    EXPECT_EQ(content.size(), size);
    EXPECT_EQ(crc32_z(0, reinterpret_cast<const Bytef*>(content.data()), content.size()), crc) << name;
    out[name] = content;
    at += 46 + name_len + le16(zip, at + 30) + le16(zip, at + 32);
  }
  return out;
}

std::span<const std::uint8_t> bytes_of(const std::string& s) { return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()}; }

TEST(ZipWriter, StoredAndDeflatedEntriesReadBack) {
  const auto dir = temp_dir("zip");
  const fs::path path = dir / "a.zip";
  std::string big(100000, 'a');
  for (std::size_t i = 0; i < big.size(); i += 7) big[i] = static_cast<char>('a' + i % 26);
  {
    auto zip = io::ZipWriter::create(path);
    ASSERT_TRUE(zip.ok());
    ASSERT_TRUE(zip->add("frames/one.txt", bytes_of("hello zip"), io::ZipMethod::kStored).ok());
    ASSERT_TRUE(zip->add("big.bin", bytes_of(big), io::ZipMethod::kDeflate).ok());
    ASSERT_TRUE(zip->add("empty", {}, io::ZipMethod::kStored).ok());
    EXPECT_FALSE(zip->add("../escape", bytes_of("x")).ok());
    EXPECT_FALSE(zip->add("/abs", bytes_of("x")).ok());
    EXPECT_FALSE(zip->add("a//b", bytes_of("x")).ok());
    EXPECT_FALSE(zip->add("", bytes_of("x")).ok());
    EXPECT_EQ(zip->entries(), 3u);
    ASSERT_TRUE(zip->finish().ok());
    EXPECT_FALSE(zip->add("late", bytes_of("x")).ok());
  }
  const std::string file = read_file(path);
  EXPECT_LT(file.size(), big.size() / 2) << "the big entry is deflated";
  auto entries = read_zip(file);
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_EQ(entries["frames/one.txt"], "hello zip");
  EXPECT_EQ(entries["big.bin"], big);
  EXPECT_EQ(entries["empty"], "");
  // An independent reader, when available: Python's zipfile tests every CRC.
  if (std::system("python3 -c 'import zipfile' > /dev/null 2>&1") == 0) {
    EXPECT_EQ(std::system(("python3 -m zipfile -t " + path.string() + " > /dev/null").c_str()), 0);
  }
  fs::remove_all(dir);
}

TEST(ZipWriter, UnwritablePathIsAnError) {
  auto zip = io::ZipWriter::create("/nonexistent-dir/x.zip");
  EXPECT_FALSE(zip.ok());
}

struct DecodedPng {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;
};

DecodedPng decode_png(const std::string& png) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  DecodedPng out;
  if (png_image_begin_read_from_memory(&image, png.data(), png.size()) == 0) return out;
  image.format = PNG_FORMAT_RGBA;
  out.width = static_cast<int>(image.width);
  out.height = static_cast<int>(image.height);
  out.rgba.resize(PNG_IMAGE_SIZE(image));
  if (png_image_finish_read(&image, nullptr, out.rgba.data(), 0, nullptr) == 0) out.rgba.clear();
  return out;
}

std::vector<std::uint8_t> gradient(int w, int h) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * 4);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      auto* p = &px[(static_cast<std::size_t>(y) * w + x) * 4];
      p[0] = static_cast<std::uint8_t>(x * 7);
      p[1] = static_cast<std::uint8_t>(y * 11);
      p[2] = static_cast<std::uint8_t>(x ^ y);
      p[3] = 255;
    }
  }
  return px;
}

TEST(PngEncoder, LosslessAndUpright) {
  const int w = 37, h = 21;
  const auto px = gradient(w, h);
  for (bool bottom_up : {false, true}) {
    auto png = stream::encode_png({w, h, bottom_up, px});
    ASSERT_TRUE(png.ok());
    const auto d = decode_png(*png);
    ASSERT_EQ(d.width, w);
    ASSERT_EQ(d.height, h);
    ASSERT_EQ(d.rgba.size(), px.size());
    for (int y = 0; y < h; ++y) {
      const int src = bottom_up ? h - 1 - y : y;
      EXPECT_EQ(0, std::memcmp(&d.rgba[static_cast<std::size_t>(y) * w * 4], &px[static_cast<std::size_t>(src) * w * 4], w * 4u))
          << "row " << y << (bottom_up ? " (bottom-up input)" : "");
    }
  }
  EXPECT_FALSE(stream::encode_png({w, h, false, std::span<const std::uint8_t>(px).subspan(4)}).ok());
  EXPECT_FALSE(stream::encode_png({0, h, false, {}}).ok());
}

TEST(MovieWriter, ZipOfPngFramesWithManifest) {
  const auto dir = temp_dir("movie");
  const auto path = dir / "m.zip";
  const int w = 16, h = 12;
  auto writer = stream::open_zip_movie(path, {w, h, 12.5, 5});
  ASSERT_TRUE(writer.ok());
  EXPECT_EQ((*writer)->extension(), "zip");
  auto px = gradient(w, h);
  for (int i = 0; i < 5; ++i) {
    px[0] = static_cast<std::uint8_t>(i);
    ASSERT_TRUE((*writer)->add_frame({w, h, true, px}).ok());
  }
  EXPECT_FALSE((*writer)->add_frame({w + 1, h, true, gradient(w + 1, h)}).ok()) << "wrong size";
  ASSERT_TRUE((*writer)->finish().ok());
  writer->reset();
  auto entries = read_zip(read_file(path));
  EXPECT_EQ(entries.size(), 6u);
  for (int i = 0; i < 5; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", i);
    ASSERT_EQ(entries.count(name), 1u) << name;
    const auto d = decode_png(entries[name]);
    EXPECT_EQ(d.width, w);
    EXPECT_EQ(d.height, h);
    // Bottom-up input: the first row in memory is the last image row.
    EXPECT_EQ(d.rgba[static_cast<std::size_t>(h - 1) * w * 4], i);
  }
  EXPECT_NE(entries["movie.txt"].find("frames 5"), std::string::npos);
  EXPECT_NE(entries["movie.txt"].find("fps 12.5"), std::string::npos);
  fs::remove_all(dir);
}

TEST(MovieWriter, FfmpegGetsRawFramesOnItsStdin) {
  // A stand-in for ffmpeg: writes what it reads on stdin to its last argument (the output path),
  // and records its arguments.
  const auto dir = temp_dir("ffmpeg");
  const auto fake = dir / "ffmpeg";
  std::ofstream(fake) << "#!/bin/sh\nfor last; do :; done\necho \"$@\" > \"$last.args\"\ncat > \"$last\"\n";
  fs::permissions(fake, fs::perms::owner_all);
  const auto out = dir / "m.mp4";
  const int w = 8, h = 6;
  auto writer = stream::open_ffmpeg_movie(fake, out, {w, h, 30.0, 3});
  ASSERT_TRUE(writer.ok()) << writer.error().message;
  EXPECT_EQ((*writer)->extension(), "mp4");
  const auto px = gradient(w, h);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE((*writer)->add_frame({w, h, true, px}).ok());
  ASSERT_TRUE((*writer)->finish().ok());
  const std::string raw = read_file(out);
  ASSERT_EQ(raw.size(), 3u * w * h * 4);
  // Rows top-down: the raw stream's first row is the bottom-up buffer's last row.
  EXPECT_EQ(0, std::memcmp(raw.data(), &px[static_cast<std::size_t>(h - 1) * w * 4], w * 4u));
  const std::string args = read_file(dir / "m.mp4.args");
  EXPECT_NE(args.find("-s 8x6"), std::string::npos) << args;
  EXPECT_NE(args.find("rawvideo"), std::string::npos);
  EXPECT_NE(args.find("-framerate 30"), std::string::npos);
  fs::remove_all(dir);
}

TEST(MovieWriter, FailingFfmpegIsAnErrorNotACrash) {
  const auto dir = temp_dir("ffmpeg-fails");
  const auto fake = dir / "ffmpeg";
  std::ofstream(fake) << "#!/bin/sh\nexit 3\n";  // exits at once: writes meet a closed pipe
  fs::permissions(fake, fs::perms::owner_all);
  auto writer = stream::open_ffmpeg_movie(fake, dir / "m.mp4", {64, 64, 25.0, 10});
  ASSERT_TRUE(writer.ok());
  const auto px = gradient(64, 64);
  bool failed = false;
  for (int i = 0; i < 200 && !failed; ++i) failed = !(*writer)->add_frame({64, 64, false, px}).ok();
  if (!failed) failed = !(*writer)->finish().ok();
  EXPECT_TRUE(failed);
  EXPECT_FALSE(stream::open_ffmpeg_movie(dir / "missing-ffmpeg", dir / "x.mp4", {8, 8, 25.0, 1}).ok());
  fs::remove_all(dir);
}

TEST(MovieWriter, FindsExecutablesOnPath) {
  EXPECT_TRUE(stream::find_executable("sh").has_value());
  EXPECT_FALSE(stream::find_executable("no-such-program-fluocast").has_value());
  EXPECT_FALSE(stream::find_executable("../sh").has_value());
}

TEST(DownloadStore, OneTimeTokensExpiryAndBounds) {
  const auto parent = temp_dir("downloads");
  session::DownloadStoreOptions options;
  options.parent = parent;
  options.max_files = 2;
  options.ttl = std::chrono::seconds(60);
  auto store = session::DownloadStore::create(options);
  ASSERT_TRUE(store.ok());
  auto& s = **store;
  auto write = [&](const std::string& content) {
    auto path = s.scratch_path("png");
    std::ofstream(path, std::ios::binary) << content;
    return path;
  };
  const auto first = write("first");
  auto t1 = s.publish(first, "a.png", "image/png");
  ASSERT_TRUE(t1.ok());
  EXPECT_EQ(t1->size(), 32u);
  auto t2 = s.publish(write("second"), "b.png", "image/png");
  auto t3 = s.publish(write("third"), "c.png", "image/png");
  ASSERT_TRUE(t2.ok() && t3.ok());
  EXPECT_EQ(s.size(), 2u) << "bounded: the oldest was dropped";
  EXPECT_FALSE(fs::exists(first));
  EXPECT_FALSE(s.take(*t1).has_value());
  auto got = s.take(*t2);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->file_name, "b.png");
  EXPECT_EQ(got->bytes, 6u);
  EXPECT_EQ(read_file(got->path), "second");
  EXPECT_FALSE(s.take(*t2).has_value()) << "one use only";
  EXPECT_FALSE(s.take("not-a-token").has_value());
  s.discard(*t3);
  EXPECT_EQ(s.size(), 0u);
  EXPECT_FALSE(s.publish(s.folder() / "missing", "x", "y").ok());
  const fs::path folder = s.folder();
  store->reset();
  EXPECT_FALSE(fs::exists(folder)) << "the store removes its folder";

  options.ttl = std::chrono::seconds(0);
  auto expiring = session::DownloadStore::create(options);
  ASSERT_TRUE(expiring.ok());
  auto path = (*expiring)->scratch_path("zip");
  std::ofstream(path) << "x";
  auto token = (*expiring)->publish(path, "m.zip", "application/zip");
  ASSERT_TRUE(token.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_FALSE((*expiring)->take(*token).has_value()) << "expired";
  EXPECT_FALSE(fs::exists(path));
  fs::remove_all(parent);
}

TEST(JobTable, StartCancelFinishAndBounds) {
  session::JobTable jobs(2);
  auto a = jobs.start(7, "movie", 11);
  auto b = jobs.start(8, "segmentation", 12, false);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NE(a->id, b->id);
  EXPECT_FALSE(jobs.start(7, "movie", 13).ok()) << "bounded";
  EXPECT_EQ(jobs.cancel(a->id, 8, false).error().code, core::ErrorCode::kPermissionDenied);
  EXPECT_EQ(jobs.cancel(b->id, 8, false).error().code, core::ErrorCode::kUnsupported);
  EXPECT_EQ(jobs.cancel(999, 7, true).error().code, core::ErrorCode::kNotFound);
  EXPECT_FALSE(a->cancelled->load());
  EXPECT_TRUE(jobs.cancel(a->id, 7, false).ok());
  EXPECT_TRUE(a->cancelled->load()) << "the flag is shared with the job's steps";
  jobs.finish(a->id);
  EXPECT_EQ(jobs.running(), 1u);
  EXPECT_EQ(jobs.find(a->id), nullptr);
  EXPECT_EQ(jobs.cancel_all_of(8), 0u) << "not cancellable";

  const auto message = session::job_progress_message(*b, 1.5, "frame 3", session::JobState::kRunning);
  fluocast::v1::ServerMessage decoded;
  std::string bytes(reinterpret_cast<const char*>(message.head.data()), message.head_size);
  for (const auto& part : message.parts) {
    if (part) bytes += *part;
  }
  ASSERT_TRUE(decoded.ParseFromString(bytes));
  ASSERT_TRUE(decoded.has_job_progress());
  EXPECT_EQ(decoded.job_progress().job_id(), b->id);
  EXPECT_EQ(decoded.job_progress().kind(), "segmentation");
  EXPECT_FLOAT_EQ(decoded.job_progress().fraction(), 1.0f);
  EXPECT_EQ(decoded.job_progress().state(), fluocast::v1::JOB_STATE_RUNNING);
  EXPECT_EQ(decoded.job_progress().request_seq(), 12u);
  EXPECT_EQ(decoded.job_progress().client_id(), 8u);
  EXPECT_GE(a->id, 1ull << 40) << "ids far from the label module's";
}

}  // namespace
}  // namespace fluocast
