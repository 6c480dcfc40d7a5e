// Time-series playback from disk against the real binary (label `bench`): a generated series
// larger than --cache-mb (so the host LRU cannot hold it and every lap reads from the files
// again) is played at a requested rate, once without prefetch and once with it. Reports frames
// received per second, timepoints shown per second (scene revisions: one per shown timepoint) and
// the MB/s of voxel data behind them, as JSON.
//
//   playback_bench [--timepoints 48] [--size 64x64x128] [--cache-mb 16] [--fps 60] [--seconds 3]
//                  [--prefetch 0,4] [--out FILE]
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "core/volume.hpp"
#include "io/tiff_writer.hpp"
#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace {

namespace fs = std::filesystem;
namespace v1 = fluocast::v1;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

struct Run {
  int prefetch = 0;
  double seconds = 0;
  int frames = 0;
  std::uint64_t timepoints_shown = 0;
  int distinct_timepoints = 0;
  bool ok = false;
};

std::vector<int> parse_list(const std::string& text) {
  std::vector<int> out;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ',');) out.push_back(std::stoi(part));
  return out;
}

Run play(const std::vector<std::string>& common, int prefetch, float fps, double seconds) {
  Run run;
  run.prefetch = prefetch;
  std::vector<std::string> args = common;
  args.insert(args.end(), {"--prefetch", std::to_string(prefetch)});
  auto server = fluocast::test::ServerProcess::start(FLUOCAST_BINARY, args);
  if (!server.ok()) {
    std::cerr << "server: " << server.error().message << "\n";
    return run;
  }
  auto client = fluocast::test::WsTestClient::connect("127.0.0.1", (*server)->port());
  if (!client.ok()) return run;
  auto& ws = **client;
  std::uint64_t seq = 1;
  v1::ClientMessage hello;
  hello.set_seq(seq++);
  hello.mutable_hello()->mutable_viewport()->set_width(128);
  hello.mutable_hello()->mutable_viewport()->set_height(128);
  ws.send(hello);
  auto first = ws.receive_until([](const v1::ServerMessage& m) { return m.has_frame(); }, 60s);
  if (!first) return run;
  ws.send(fluocast::test::make_frame_ack(seq++, first->frame()));
  v1::ClientMessage play;
  play.set_seq(seq++);
  play.mutable_playback()->set_playing(true);
  play.mutable_playback()->set_fps(fps);
  play.mutable_playback()->set_loop(true);
  ws.send(play);
  std::uint64_t first_revision = 0, last_revision = 0;
  std::vector<bool> seen;
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (Clock::now() < end) {
    auto m = ws.receive(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()) + 1ms);
    if (!m) break;
    if (!m->has_frame()) continue;
    ws.send(fluocast::test::make_frame_ack(seq++, m->frame()));
    if (first_revision == 0) first_revision = m->frame().scene_revision();
    last_revision = m->frame().scene_revision();
    const auto t = m->frame().timepoint();
    if (seen.size() <= t) seen.resize(t + 1, false);
    if (!seen[t]) ++run.distinct_timepoints;
    seen[t] = true;
    ++run.frames;
  }
  run.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  // Each shown timepoint is one scene revision (nothing else changes during the run).
  run.timepoints_shown = last_revision > first_revision ? last_revision - first_revision : 0;
  run.ok = run.frames > 0;
  (*server)->stop();
  return run;
}

}  // namespace

int main(int argc, char** argv) {
  int timepoints = 48;
  glm::ivec3 dims{64, 64, 128};
  int cache_mb = 16;
  float fps = 60.0f;
  double seconds = 3.0;
  std::vector<int> prefetches{0, 4};
  std::string out_path;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--timepoints") timepoints = std::stoi(next());
    else if (a == "--size") {
      const std::string s = next();
      if (std::sscanf(s.c_str(), "%dx%dx%d", &dims.x, &dims.y, &dims.z) != 3) return 2;
    } else if (a == "--cache-mb") cache_mb = std::stoi(next());
    else if (a == "--fps") fps = std::stof(next());
    else if (a == "--seconds") seconds = std::stod(next());
    else if (a == "--prefetch") prefetches = parse_list(next());
    else if (a == "--out") out_path = next();
    else {
      std::cerr << "unknown option " << a << "\n";
      return 2;
    }
  }
  const fs::path root = fs::temp_directory_path() / ("fluocast-playback-bench-" + std::to_string(::getpid()));
  fs::create_directories(root / "series");
  // Noise-like content so Deflate cannot shrink the files to nothing (decode cost stays real).
  std::uint32_t state = 12345;
  for (int t = 0; t < timepoints; ++t) {
    fluocast::core::Volume v(dims, fluocast::core::DataType::kU8, {1.0, 1.0, 1.0});
    auto data = v.as<std::uint8_t>();
    for (auto& voxel : data) {
      state = state * 1664525u + 1013904223u;
      voxel = static_cast<std::uint8_t>((state >> 24) & 0x3F);
    }
    for (int z = 0; z < dims.z; ++z) data[v.index((t * 3) % dims.x, dims.y / 2, z)] = 255;
    const auto written = fluocast::io::write_tiff(root / "series" / ("bench_T" + std::to_string(t) + ".tif"), v);
    if (!written.ok()) {
      std::cerr << written.error().message << "\n";
      return 1;
    }
  }
  const double timepoint_mb = static_cast<double>(dims.x) * dims.y * dims.z / (1024.0 * 1024.0);
  const std::vector<std::string> common{"serve", "--data-root", root.string(), "--dataset", "series", "--port", "0",
                                        "--bind", "127.0.0.1", "--no-adaptive", "--cache-mb", std::to_string(cache_mb)};
  std::vector<Run> runs;
  for (int prefetch : prefetches) runs.push_back(play(common, prefetch, fps, seconds));
  fs::remove_all(root);

  std::ostringstream o;
  o << "{\n  \"bench\": \"playback\",\n  \"timepoints\": " << timepoints << ",\n  \"dims\": [" << dims.x << ", " << dims.y
    << ", " << dims.z << "],\n  \"timepoint_mb\": " << timepoint_mb << ",\n  \"series_mb\": " << timepoint_mb * timepoints
    << ",\n  \"cache_mb\": " << cache_mb << ",\n  \"fps_requested\": " << fps << ",\n  \"runs\": [";
  bool all_ok = true;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const Run& r = runs[i];
    all_ok = all_ok && r.ok;
    const double tps = r.seconds > 0 ? static_cast<double>(r.timepoints_shown) / r.seconds : 0.0;
    o << (i == 0 ? "\n" : ",\n") << "    {\"prefetch\": " << r.prefetch << ", \"seconds\": " << r.seconds
      << ", \"frames_per_s\": " << (r.seconds > 0 ? r.frames / r.seconds : 0.0) << ", \"timepoints_per_s\": " << tps
      << ", \"mb_per_s\": " << tps * timepoint_mb << ", \"distinct_timepoints_in_frames\": " << r.distinct_timepoints
      << ", \"ok\": " << (r.ok ? "true" : "false") << "}";
  }
  o << "\n  ]\n}\n";
  std::cout << o.str();
  if (!out_path.empty()) std::ofstream(out_path) << o.str();
  return all_ok ? 0 : 1;
}
