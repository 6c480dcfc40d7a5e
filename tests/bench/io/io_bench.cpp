// I/O figures of issue #3 (not a test): open time of a 200-timepoint series vs one timepoint,
// time to first timepoint, playback throughput from disk and from the cache next to the raw
// sequential read speed of the same files. Writes JSON to argv[1] (default io_bench.json).
// Files are written fresh, so "disk" reads are served by the OS page cache: the figures are
// decode + copy costs, an upper bound on what a cold disk gives.
#include <tiffio.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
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

// One measured layout: timepoint size and series length.
struct Config {
  const char* label;
  int width, height, depth, series;
  int runs = 3;  // best of `runs` per figure
};
constexpr double kMiB = 1024.0 * 1024.0;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

void write_timepoint(const Config& cfg, const fs::path& path, int t) {
  TIFF* tif = TIFFOpen(path.c_str(), "w");
  std::vector<std::uint16_t> plane(static_cast<std::size_t>(cfg.width) * cfg.height);
  for (int z = 0; z < cfg.depth; ++z) {
    for (std::size_t i = 0; i < plane.size(); ++i) plane[i] = static_cast<std::uint16_t>((i * 7 + z * 13 + t) & 4095);
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, cfg.width);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, cfg.height);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 16);
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, cfg.height);
    TIFFWriteEncodedStrip(tif, 0, plane.data(), static_cast<tmsize_t>(plane.size() * 2));
    TIFFWriteDirectory(tif);
  }
  TIFFClose(tif);
}

// Best of `runs` timings of f().
template <typename F>
double best_of(int runs, F f) {
  double best = 1e30;
  for (int i = 0; i < runs; ++i) {
    auto start = Clock::now();
    if (!f()) return -1.0;
    best = std::min(best, seconds_since(start));
  }
  return best;
}

}  // namespace

// Runs every measurement on one layout and returns its JSON object.
std::string run(const Config& cfg) {
  std::random_device rd;
  const fs::path root = fs::temp_directory_path() / ("fluocast_io_bench_" + std::to_string(rd()));
  const fs::path series = root / "series", single = root / "single";
  fs::create_directories(series);
  fs::create_directories(single);
  for (int t = 0; t < cfg.series; ++t) write_timepoint(cfg, series / ("embryo_T" + std::to_string(t) + ".tif"), t);
  write_timepoint(cfg, single / "embryo_T0.tif", 0);
  const double tp_mib = cfg.width * cfg.height * cfg.depth * 2 / kMiB;

  // Open times (best of 2*runs+1, alternating): metadata of every timepoint + data of the first.
  // Best-of because other processes on a shared machine only ever add time.
  std::vector<double> open_one, open_series;
  for (int i = 0; i < 2 * cfg.runs + 1; ++i) {
    auto s0 = Clock::now();
    auto a = fluocast::io::open_dataset(single.string());
    open_one.push_back(seconds_since(s0));
    auto s1 = Clock::now();
    auto b = fluocast::io::open_dataset(series.string());
    open_series.push_back(seconds_since(s1));
    if (!a || !b) return {};
  }

  // Raw sequential read of the same files.
  std::vector<char> buffer(8 << 20);
  std::uint64_t raw_bytes = 0;
  const double raw_s = best_of(cfg.runs, [&] {
    raw_bytes = 0;
    for (int t = 0; t < cfg.series; ++t) {
      std::ifstream in(series / ("embryo_T" + std::to_string(t) + ".tif"), std::ios::binary);
      while (in.read(buffer.data(), static_cast<std::streamsize>(buffer.size())) || in.gcount() > 0) {
        raw_bytes += static_cast<std::uint64_t>(in.gcount());
      }
    }
    return true;
  });

  // Time to first timepoint through the store (open + timepoint 0), best of 3.
  const double time_to_first_s = best_of(cfg.runs, [&] {
    fluocast::io::DatasetStore store;
    auto ds = store.open(series.string());
    return ds.ok() && ds.value()->timepoint(0).ok();
  });

  // Playback from disk: a cache too small to hit, every timepoint decoded.
  const double disk_s = best_of(cfg.runs, [&] {
    fluocast::io::StoreOptions cold_options;
    cold_options.cache_bytes = 1;  // keeps nothing
    fluocast::io::DatasetStore cold(cold_options);
    auto ds = cold.open(series.string());
    if (!ds) return false;
    for (int t = 0; t < cfg.series; ++t) {
      if (!ds.value()->timepoint(t)) return false;
    }
    return true;
  });

  // Playback with prefetch (4 ahead) into a cache of a few timepoints (the serving case for a
  // series larger than memory: evicted buffers are reused by malloc, as in the disk run), then
  // lookups of the cached ones. A cache that keeps the whole series instead pays first-touch
  // page faults for every new timepoint (expensive in this VM: ~20 us per 4 KiB page).
  const std::size_t tp_bytes = static_cast<std::size_t>(cfg.width) * cfg.height * cfg.depth * 2;
  constexpr int kWindow = 8;
  auto playback = [&](int threads, double& prefetch_s, double& cache_s, std::uint64_t& hits, std::uint64_t& misses) {
    prefetch_s = best_of(cfg.runs, [&] {
      fluocast::io::StoreOptions options;
      options.cache_bytes = tp_bytes * kWindow;
      options.io_threads = threads;
      fluocast::io::DatasetStore store(options);
      auto ds = store.open(series.string());
      if (!ds) return false;
      for (int t = 0; t < cfg.series; ++t) {
        ds.value()->prefetch(t, 4, false);
        if (!ds.value()->timepoint(t)) return false;
      }
      const int cached_from = std::max(0, cfg.series - 4);  // the last ones are certainly cached
      cache_s = best_of(cfg.runs, [&] {
        for (int i = 0; i < 1000; ++i) {
          if (!ds.value()->cached(cached_from + i % (cfg.series - cached_from))) return false;
        }
        return true;
      }) / 1000.0;
      hits = store.stats().hits;
      misses = store.stats().misses;
      return true;
    });
  };
  double prefetch1_s = 0, prefetch2_s = 0, cache_s = 0;
  std::uint64_t hits = 0, misses = 0;
  playback(1, prefetch1_s, cache_s, hits, misses);
  playback(2, prefetch2_s, cache_s, hits, misses);
  if (raw_s < 0 || time_to_first_s < 0 || disk_s < 0 || prefetch1_s < 0 || prefetch2_s < 0) {
    return {};
  }

  std::error_code ec;
  fs::remove_all(root, ec);

  const double one = *std::min_element(open_one.begin(), open_one.end());
  const double many = *std::min_element(open_series.begin(), open_series.end());
  char text[4096];
  std::snprintf(text, sizeof text,
                "{\n  \"label\": \"%s\",\n  \"timepoint\": {\"x\": %d, \"y\": %d, \"z\": %d, \"dtype\": \"u16\", \"mib\": %.3f},\n"
                "  \"open_1_timepoint_ms\": %.3f,\n  \"open_%d_timepoints_ms\": %.3f,\n"
                "  \"open_ratio\": %.3f,\n  \"open_ratio_goal\": 1.5,\n"
                "  \"time_to_first_timepoint_ms\": %.3f,\n"
                "  \"raw_sequential_read_mib_s\": %.1f,\n"
                "  \"playback_disk_timepoints_s\": %.1f,\n  \"playback_disk_mib_s\": %.1f,\n"
                "  \"playback_prefetch_1_thread_mib_s\": %.1f,\n"
                "  \"playback_prefetch_2_threads_timepoints_s\": %.1f,\n  \"playback_prefetch_2_threads_mib_s\": %.1f,\n"
                "  \"playback_cache_lookup_us\": %.3f,\n"
                "  \"cache_hits\": %llu,\n  \"cache_misses\": %llu,\n"
                "  \"note\": \"files freshly written: disk figures are page-cache reads plus decode; each figure is the best of several runs\"\n}\n",
                cfg.label, cfg.width, cfg.height, cfg.depth, tp_mib, one * 1e3, cfg.series, many * 1e3, many / one, time_to_first_s * 1e3,
                raw_bytes / kMiB / raw_s, cfg.series / disk_s, cfg.series * tp_mib / disk_s, cfg.series * tp_mib / prefetch1_s,
                cfg.series / prefetch2_s, cfg.series * tp_mib / prefetch2_s, cache_s * 1e6,
                static_cast<unsigned long long>(hits), static_cast<unsigned long long>(misses));
  return text;
}

int main(int argc, char** argv) {
  // io_bench [OUT.json] [RUNS]: RUNS (default 3) repetitions per figure, the best kept.
  const std::string out_path = argc > 1 ? argv[1] : "io_bench.json";
  const int runs = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  // Many small timepoints (per-file overhead, the 200-timepoint open goal) and a few large
  // ones (closer to confocal stacks: decode and copy bandwidth).
  const Config configs[] = {{"series_200_small", 128, 128, 16, 200, runs}, {"series_8_large", 256, 256, 32, 8, runs}};
  std::string json = "[\n";
  for (const Config& cfg : configs) {
    const std::string result = run(cfg);
    if (result.empty()) {
      std::cerr << "io_bench: a read failed (" << cfg.label << ")\n";
      return 1;
    }
    json += (json.size() > 2 ? ",\n" : "") + result;
  }
  json += "]\n";
  std::ofstream(out_path) << json;
  std::cout << json;
  return 0;
}
