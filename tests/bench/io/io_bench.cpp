// I/O figures of issue #3 (not a test): open time of a 200-timepoint series vs one timepoint,
// time to first timepoint, playback throughput from disk and from the cache next to the raw
// sequential read speed of the same files. Writes JSON to argv[1] (default io_bench.json).
// Files are written fresh, so "disk" reads are served by the OS page cache: the figures are
// decode + copy costs, an upper bound on what a cold disk gives.
#include <tiffio.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "io/dataset_store.hpp"
#include "io/open_dataset.hpp"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

constexpr int kWidth = 128, kHeight = 128, kDepth = 16, kSeries = 200;
constexpr double kMiB = 1024.0 * 1024.0;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

void write_timepoint(const fs::path& path, int t) {
  TIFF* tif = TIFFOpen(path.c_str(), "w");
  std::vector<std::uint16_t> plane(static_cast<std::size_t>(kWidth) * kHeight);
  for (int z = 0; z < kDepth; ++z) {
    for (std::size_t i = 0; i < plane.size(); ++i) plane[i] = static_cast<std::uint16_t>((i * 7 + z * 13 + t) & 4095);
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, kWidth);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, kHeight);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 16);
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, kHeight);
    TIFFWriteEncodedStrip(tif, 0, plane.data(), static_cast<tmsize_t>(plane.size() * 2));
    TIFFWriteDirectory(tif);
  }
  TIFFClose(tif);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  const std::string out_path = argc > 1 ? argv[1] : "io_bench.json";
  std::random_device rd;
  const fs::path root = fs::temp_directory_path() / ("fluocast_io_bench_" + std::to_string(rd()));
  const fs::path series = root / "series", single = root / "single";
  fs::create_directories(series);
  fs::create_directories(single);
  for (int t = 0; t < kSeries; ++t) write_timepoint(series / ("embryo_T" + std::to_string(t) + ".tif"), t);
  write_timepoint(single / "embryo_T0.tif", 0);
  const double tp_mib = kWidth * kHeight * kDepth * 2 / kMiB;

  // Open times (median of 5): metadata of every timepoint + data of the first.
  std::vector<double> open_one, open_series;
  for (int i = 0; i < 5; ++i) {
    auto s0 = Clock::now();
    auto a = fluocast::io::open_dataset(single.string());
    open_one.push_back(seconds_since(s0));
    auto s1 = Clock::now();
    auto b = fluocast::io::open_dataset(series.string());
    open_series.push_back(seconds_since(s1));
    if (!a || !b) { std::cerr << "open failed\n"; return 1; }
  }

  // Raw sequential read of the same files.
  std::vector<char> buffer(8 << 20);
  auto raw_start = Clock::now();
  std::uint64_t raw_bytes = 0;
  for (int t = 0; t < kSeries; ++t) {
    std::ifstream in(series / ("embryo_T" + std::to_string(t) + ".tif"), std::ios::binary);
    while (in.read(buffer.data(), static_cast<std::streamsize>(buffer.size())) || in.gcount() > 0) raw_bytes += static_cast<std::uint64_t>(in.gcount());
  }
  const double raw_s = seconds_since(raw_start);

  // Playback from disk: a cache too small to hit, every timepoint decoded.
  fluocast::io::StoreOptions cold_options;
  cold_options.cache_bytes = 1;  // keeps nothing
  fluocast::io::DatasetStore cold(cold_options);
  auto first_start = Clock::now();
  auto cold_ds = cold.open(series.string());
  const double time_to_first_s = seconds_since(first_start);
  if (!cold_ds) { std::cerr << cold_ds.error().message << "\n"; return 1; }
  auto disk_start = Clock::now();
  for (int t = 0; t < kSeries; ++t) {
    if (!cold_ds.value()->timepoint(t)) { std::cerr << "read failed\n"; return 1; }
  }
  const double disk_s = seconds_since(disk_start);

  // Playback with prefetch (2 I/O threads, 4 ahead) into a cache that holds the series.
  fluocast::io::StoreOptions warm_options;
  warm_options.cache_bytes = std::size_t{512} << 20;
  fluocast::io::DatasetStore warm(warm_options);
  auto warm_ds = warm.open(series.string());
  if (!warm_ds) return 1;
  auto prefetch_start = Clock::now();
  for (int t = 0; t < kSeries; ++t) {
    warm_ds.value()->prefetch(t, 4, false);
    if (!warm_ds.value()->timepoint(t)) return 1;
  }
  const double prefetch_s = seconds_since(prefetch_start);
  // Second pass: everything is in the cache.
  auto cache_start = Clock::now();
  for (int t = 0; t < kSeries; ++t) {
    if (!warm_ds.value()->timepoint(t)) return 1;
  }
  const double cache_s = seconds_since(cache_start);
  const auto stats = warm.stats();

  std::error_code ec;
  fs::remove_all(root, ec);

  const double one = median(open_one), many = median(open_series);
  std::ofstream json(out_path);
  char text[2048];
  std::snprintf(text, sizeof text,
                "{\n  \"timepoint\": {\"x\": %d, \"y\": %d, \"z\": %d, \"dtype\": \"u16\", \"mib\": %.3f},\n"
                "  \"open_1_timepoint_ms\": %.3f,\n  \"open_%d_timepoints_ms\": %.3f,\n"
                "  \"open_ratio\": %.3f,\n  \"open_ratio_goal\": 1.5,\n"
                "  \"time_to_first_timepoint_ms\": %.3f,\n"
                "  \"raw_sequential_read_mib_s\": %.1f,\n"
                "  \"playback_disk_timepoints_s\": %.1f,\n  \"playback_disk_mib_s\": %.1f,\n"
                "  \"playback_prefetch_timepoints_s\": %.1f,\n  \"playback_prefetch_mib_s\": %.1f,\n"
                "  \"playback_cache_timepoints_s\": %.1f,\n  \"playback_cache_mib_s\": %.1f,\n"
                "  \"cache_hits\": %llu,\n  \"cache_misses\": %llu,\n"
                "  \"note\": \"files freshly written: disk figures are page-cache reads plus decode\"\n}\n",
                kWidth, kHeight, kDepth, tp_mib, one * 1e3, kSeries, many * 1e3, many / one, time_to_first_s * 1e3,
                raw_bytes / kMiB / raw_s, kSeries / disk_s, kSeries * tp_mib / disk_s, kSeries / prefetch_s,
                kSeries * tp_mib / prefetch_s, kSeries / cache_s, kSeries * tp_mib / cache_s,
                static_cast<unsigned long long>(stats.hits), static_cast<unsigned long long>(stats.misses));
  json << text;
  std::cout << text;
  return 0;
}
