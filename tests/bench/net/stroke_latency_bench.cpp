// Stroke-to-visible-frame latency (issue #6 point 9) on loopback, per cubic demo region size
// (64³ and 128³ by default, --full adds 256³): the real fluocast binary serves the demo at that
// size; a client paints N strokes across the view (select, then append) and measures, per stroke,
// the time from sending the Brush message to (a) the SelectionState and (b) the first Frame whose
// input_seq reflects the stroke, i.e. the tinted image on screen.
// Against it, on the same data: the straightforward multithreaded CPU implementation (the CPU twin,
// tests/reference/segment: seed pass + Jacobi diffusion over std::threads) paints the first
// --cpu-strokes strokes, built from the same Brush messages by the session's own translation
// (stroke_from_proto with the welcome scene), timed from request to mask; a CPU renderer would
// still have to draw the frame, so this is a lower bound of a CPU stroke-to-visible-frame.
// Writes JSON (median, p95, min, max in ms per size) to --out and stdout.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/demo_dataset.hpp"
#include "reference/segment/paint_reference.hpp"
#include "latency_summary.hpp"
#include "server_process.hpp"
#include "session/scene_codec.hpp"
#include "session/selection_codec.hpp"
#include "ws_test_client.hpp"

namespace {

namespace v1 = fluocast::v1;
namespace core = fluocast::core;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

using fluocast::bench::json;
using fluocast::bench::summarize;
using Summary = fluocast::bench::LatencySummary;

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }


struct Options {
  std::string out_path;
  std::string binary = FLUOCAST_BINARY;
  std::vector<glm::ivec3> sizes{{64, 64, 64}, {128, 128, 128}};
  int view = 128;
  int strokes = 4;
  int cpu_strokes = 2;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
};

bool parse_dims(const std::string& text, glm::ivec3& dims) {
  int x = 0, y = 0, z = 0;
  if (std::sscanf(text.c_str(), "%dx%dx%d", &x, &y, &z) == 3) {
    dims = {x, y, z};
  } else if (std::sscanf(text.c_str(), "%d", &x) == 1) {
    dims = glm::ivec3(x);
  } else {
    return false;
  }
  return dims.x >= 8 && dims.y >= 8 && dims.z >= 8 && dims.x <= 1024 && dims.y <= 1024 && dims.z <= 1024;
}

bool parse(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--out") {
      o.out_path = next();
    } else if (a == "--binary") {
      o.binary = next();
    } else if (a == "--full") {
      o.sizes = {{64, 64, 64}, {128, 128, 128}, {256, 256, 256}};
    } else if (a == "--sizes" || a == "--demo-size") {
      o.sizes.clear();
      std::stringstream ss(next());
      std::string part;
      while (std::getline(ss, part, ',')) {
        glm::ivec3 d;
        if (!parse_dims(part, d)) return false;
        o.sizes.push_back(d);
      }
      if (o.sizes.empty()) return false;
    } else if (a == "--view") {
      o.view = std::atoi(next().c_str());
      if (o.view < 16 || o.view > 4096) return false;
    } else if (a == "--strokes") {
      o.strokes = std::atoi(next().c_str());
      if (o.strokes < 1 || o.strokes > 1000) return false;
    } else if (a == "--cpu-strokes") {
      o.cpu_strokes = std::atoi(next().c_str());
      if (o.cpu_strokes < 0) return false;
    } else if (a == "--threads") {
      o.threads = std::atoi(next().c_str());
      if (o.threads < 1 || o.threads > 256) return false;
    } else {
      return false;
    }
  }
  return true;
}

std::string dims_text(glm::ivec3 d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

// Stroke s of the run: select first, then append, each a horizontal line lower than the last.
v1::ClientMessage brush_message(int s, int strokes, int view, const v1::Camera& camera, std::uint64_t seq) {
  v1::ClientMessage m;
  m.set_seq(seq);
  auto* b = m.mutable_brush();
  b->set_channel_index(0);
  b->set_type(s == 0 ? v1::BRUSH_TYPE_SELECT : v1::BRUSH_TYPE_APPEND);
  b->set_stroke_id(static_cast<std::uint64_t>(s + 1));
  b->mutable_settings()->set_seed_threshold(0.1f);
  *b->mutable_camera() = camera;
  b->mutable_viewport()->set_width(static_cast<std::uint32_t>(view));
  b->mutable_viewport()->set_height(static_cast<std::uint32_t>(view));
  const double y = 0.3 + 0.4 * s / std::max(1, strokes - 1);
  for (int i = 0; i <= 16; ++i) {
    auto* p = b->add_points();
    p->set_x(static_cast<float>(0.25 + 0.5 * i / 16.0));
    p->set_y(static_cast<float>(y));
    p->set_pressure(0.5f);
  }
  return m;
}

struct RegionResult {
  std::vector<double> to_state, to_frame, cpu_to_mask;
  std::vector<double> voxels, cpu_voxels;
};

// The GPU service for one demo size: a server process, one client, `strokes` strokes.
bool measure_service(const Options& o, glm::ivec3 dims, RegionResult& r, v1::Scene& scene_out) {
  auto server = fluocast::test::ServerProcess::start(
      o.binary, {"serve", "--demo", "--demo-size", dims_text(dims), "--port", "0", "--bind", "127.0.0.1"});
  if (!server) {
    std::cerr << "stroke_latency_bench: " << server.error().message << "\n";
    return false;
  }
  auto client = fluocast::test::WsTestClient::connect("127.0.0.1", (*server)->port());
  if (!client) {
    std::cerr << "stroke_latency_bench: " << client.error().message << "\n";
    return false;
  }
  auto& ws = **client;
  std::uint64_t seq = 1;
  v1::ClientMessage hello;
  hello.set_seq(seq);
  hello.mutable_hello()->mutable_viewport()->set_width(static_cast<std::uint32_t>(o.view));
  hello.mutable_hello()->mutable_viewport()->set_height(static_cast<std::uint32_t>(o.view));
  ws.send(hello);
  auto ack = [&](const v1::ServerMessage& m) {
    if (m.has_frame()) ws.send(fluocast::test::make_frame_ack(++seq, m.frame()));
  };
  auto welcome = ws.receive_until([](const v1::ServerMessage& m) { return m.has_welcome(); }, 60s, ack);
  if (!welcome) {
    std::cerr << "stroke_latency_bench: no welcome\n";
    return false;
  }
  scene_out = welcome->welcome().scene();
  const v1::Camera camera = scene_out.view().camera();
  // Let the first still frame settle.
  ws.receive_until([](const v1::ServerMessage& m) { return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL; },
                   60s, ack);
  for (int s = 0; s < o.strokes; ++s) {
    const std::uint64_t stroke_seq = ++seq;
    const v1::ClientMessage m = brush_message(s, o.strokes, o.view, camera, stroke_seq);
    const auto start = Clock::now();
    ws.send(m);
    bool have_state = false;
    auto frame = ws.receive_until(
        [&](const v1::ServerMessage& msg) {
          if (msg.has_selection_state() && !have_state) {
            have_state = true;
            r.to_state.push_back(ms_since(start));
            r.voxels.push_back(static_cast<double>(msg.selection_state().selected_voxels()));
          }
          if (msg.has_error()) return true;
          return msg.has_frame() && msg.frame().input_seq() >= stroke_seq;
        },
        300s, ack);
    if (!frame || frame->has_error() || !have_state) {
      std::cerr << "stroke_latency_bench: stroke " << s << " failed"
                << (frame && frame->has_error() ? ": " + frame->error().message() : "") << "\n";
      return false;
    }
    r.to_frame.push_back(ms_since(start));
    ack(*frame);
  }
  (*server)->stop();
  return true;
}

// The CPU twin on the same demo data with the same strokes, translated as the session does.
bool measure_cpu(const Options& o, glm::ivec3 dims, const v1::Scene& scene_proto, RegionResult& r) {
  core::DemoOptions demo;
  demo.dims = dims;
  const auto dataset = core::make_demo_dataset(demo);
  auto tp = dataset->timepoint(0);
  if (!tp) return false;
  const core::Volume& channel = *(*tp)->channels[0];
  auto scene = fluocast::session::scene_from_proto(scene_proto, dataset->info().channel_count);
  if (!scene) {
    std::cerr << "stroke_latency_bench: welcome scene: " << scene.error().message << "\n";
    return false;
  }
  const fluocast::session::StrokeContext context{&*scene, channel.dims(), channel.spacing_um(), o.view, o.view};
  core::Volume mask(channel.dims(), core::DataType::kU8, channel.spacing_um());
  for (int s = 0; s < std::min(o.cpu_strokes, o.strokes); ++s) {
    const v1::ClientMessage m = brush_message(s, o.strokes, o.view, scene_proto.view().camera(), 1);
    const auto start = Clock::now();
    auto request = fluocast::session::stroke_from_proto(m.brush(), context);
    if (!request) {
      std::cerr << "stroke_latency_bench: " << request.error().message << "\n";
      return false;
    }
    auto painted = fluocast::reference::paint_stroke(channel, scene->channels[0], *request, mask, o.threads);
    if (!painted) {
      std::cerr << "stroke_latency_bench: CPU twin: " << painted.error().message << "\n";
      return false;
    }
    r.cpu_to_mask.push_back(ms_since(start));
    mask = std::move(painted->mask);
    std::size_t selected = 0;
    for (std::uint8_t v : mask.as<std::uint8_t>()) selected += v >= 128 ? 1 : 0;
    r.cpu_voxels.push_back(static_cast<double>(selected));
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (!parse(argc, argv, o)) {
    std::cerr << "usage: stroke_latency_bench [--out FILE] [--binary PATH] [--sizes 64,128 | --full] [--view PX]\n"
                 "                            [--strokes N] [--cpu-strokes N] [--threads N]\n";
    return 2;
  }
  std::ostringstream out;
  out << "{\"bench\":\"stroke_latency\",\"view\":" << o.view << ",\"strokes\":" << o.strokes
      << ",\"cpu_strokes\":" << std::min(o.cpu_strokes, o.strokes) << ",\"cpu_threads\":" << o.threads
      << ",\"regions\":[";
  for (std::size_t i = 0; i < o.sizes.size(); ++i) {
    const glm::ivec3 dims = o.sizes[i];
    RegionResult r;
    v1::Scene scene;
    if (!measure_service(o, dims, r, scene)) return 1;
    if (!measure_cpu(o, dims, scene, r)) return 1;
    const Summary frame = summarize(r.to_frame);
    const Summary cpu = summarize(r.cpu_to_mask);
    std::fprintf(stderr, "%s: stroke -> visible frame median %.1f ms (p95 %.1f) | CPU twin x%d stroke -> mask median %.1f ms\n",
                 dims_text(dims).c_str(), frame.median, frame.p95, o.threads, cpu.median);
    const std::size_t compared = r.cpu_voxels.size();
    out << (i == 0 ? "" : ",") << "{\"demo_size\":\"" << dims_text(dims) << "\",\"voxels\":"
        << static_cast<std::uint64_t>(dims.x) * dims.y * dims.z
        << ",\"stroke_to_selection_state\":" << json(summarize(r.to_state))
        << ",\"stroke_to_visible_frame\":" << json(frame)
        << ",\"cpu_twin_stroke_to_mask\":" << json(cpu)
        << ",\"final_selected_voxels\":" << (r.voxels.empty() ? 0.0 : r.voxels.back())
        << ",\"gpu_selected_after_cpu_strokes\":" << (compared == 0 ? 0.0 : r.voxels[compared - 1])
        << ",\"cpu_selected_after_cpu_strokes\":" << (compared == 0 ? 0.0 : r.cpu_voxels.back()) << "}";
  }
  out << "]}\n";
  if (!o.out_path.empty()) std::ofstream(o.out_path) << out.str();
  std::cout << out.str();
  return 0;
}
