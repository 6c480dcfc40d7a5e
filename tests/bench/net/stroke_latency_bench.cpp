// Stroke-to-visible-frame latency (issue #6 point 9) on loopback: the real fluocast binary serves
// the demo at --demo-size (128³ by default); a client paints N strokes across the view (select,
// then append) and measures, per stroke, the time from sending the Brush message to (a) the
// SelectionState and (b) the first Frame whose input_seq reflects the stroke, i.e. the tinted
// image on screen. Writes JSON (median, p95, min, max in ms) to --out or stdout.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace {

namespace v1 = fluocast::v1;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

struct Summary {
  double median = 0, p95 = 0, min = 0, max = 0;
  std::size_t count = 0;
};

Summary summarize(std::vector<double> v) {
  Summary s;
  s.count = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto pct = [&](double p) {
    const double pos = p * static_cast<double>(v.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const auto hi = std::min(v.size() - 1, lo + 1);
    return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
  };
  s.median = pct(0.5);
  s.p95 = pct(0.95);
  s.min = v.front();
  s.max = v.back();
  return s;
}

std::string json(const Summary& s) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(2);
  o << "{\"count\":" << s.count << ",\"median_ms\":" << s.median << ",\"p95_ms\":" << s.p95 << ",\"min_ms\":" << s.min
    << ",\"max_ms\":" << s.max << "}";
  return o.str();
}

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

}  // namespace

int main(int argc, char** argv) {
  std::string out_path;
  std::string binary = FLUOCAST_BINARY;
  std::string demo_size = "128x128x128";
  int view = 256;
  int strokes = 6;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--out") out_path = next();
    else if (a == "--binary") binary = next();
    else if (a == "--demo-size") demo_size = next();
    else if (a == "--view") view = std::stoi(next());
    else if (a == "--strokes") strokes = std::stoi(next());
    else {
      std::cerr << "usage: stroke_latency_bench [--out FILE] [--binary PATH] [--demo-size XxYxZ] [--view PX] [--strokes N]\n";
      return 2;
    }
  }
  auto server = fluocast::test::ServerProcess::start(
      binary, {"serve", "--demo", "--demo-size", demo_size, "--port", "0", "--bind", "127.0.0.1"});
  if (!server) {
    std::cerr << "stroke_latency_bench: " << server.error().message << "\n";
    return 1;
  }
  auto client = fluocast::test::WsTestClient::connect("127.0.0.1", (*server)->port());
  if (!client) {
    std::cerr << "stroke_latency_bench: " << client.error().message << "\n";
    return 1;
  }
  auto& ws = **client;
  std::uint64_t seq = 1;
  v1::ClientMessage hello;
  hello.set_seq(seq);
  hello.mutable_hello()->mutable_viewport()->set_width(static_cast<std::uint32_t>(view));
  hello.mutable_hello()->mutable_viewport()->set_height(static_cast<std::uint32_t>(view));
  ws.send(hello);
  auto ack = [&](const v1::ServerMessage& m) {
    if (m.has_frame()) ws.send(fluocast::test::make_frame_ack(++seq, m.frame()));
  };
  auto welcome = ws.receive_until([](const v1::ServerMessage& m) { return m.has_welcome(); }, 60s, ack);
  if (!welcome) {
    std::cerr << "stroke_latency_bench: no welcome\n";
    return 1;
  }
  const v1::Camera camera = welcome->welcome().scene().view().camera();
  // Let the first still frame settle.
  ws.receive_until([](const v1::ServerMessage& m) { return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL; },
                   60s, ack);

  std::vector<double> to_state;
  std::vector<double> to_frame;
  std::vector<double> voxels;
  for (int s = 0; s < strokes; ++s) {
    v1::ClientMessage m;
    m.set_seq(++seq);
    const std::uint64_t stroke_seq = seq;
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
    const auto start = Clock::now();
    ws.send(m);
    bool have_state = false;
    auto frame = ws.receive_until(
        [&](const v1::ServerMessage& msg) {
          if (msg.has_selection_state() && !have_state) {
            have_state = true;
            to_state.push_back(ms_since(start));
            voxels.push_back(static_cast<double>(msg.selection_state().selected_voxels()));
          }
          if (msg.has_error()) return true;
          return msg.has_frame() && msg.frame().input_seq() >= stroke_seq;
        },
        120s, ack);
    if (!frame || frame->has_error() || !have_state) {
      std::cerr << "stroke_latency_bench: stroke " << s << " failed" << (frame && frame->has_error() ? ": " + frame->error().message() : "")
                << "\n";
      return 1;
    }
    to_frame.push_back(ms_since(start));
    ack(*frame);
  }
  std::ostringstream o;
  o << "{\"bench\":\"stroke_latency\",\"demo_size\":\"" << demo_size << "\",\"view\":" << view
    << ",\"strokes\":" << strokes << ",\"stroke_to_selection_state\":" << json(summarize(to_state))
    << ",\"stroke_to_visible_frame\":" << json(summarize(to_frame)) << ",\"final_selected_voxels\":"
    << (voxels.empty() ? 0.0 : voxels.back()) << "}\n";
  if (out_path.empty()) {
    std::cout << o.str();
  } else {
    std::ofstream(out_path) << o.str();
    std::cout << o.str();
  }
  (*server)->stop();
  return 0;
}
