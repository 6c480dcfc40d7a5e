// Many clients against the real binary (issue #5 point 9): 1, 4, 16 and 64 clients in one
// session, and 8 sessions x 4 clients (cross-session fairness). In each session one client drags
// the camera at 30 Hz; every client acks its frames as a browser does. Reports per configuration:
// frames/s per client (mean, min, max), per-session frames/s and its spread (max-min over mean),
// the drivers' input-to-frame latency (median, p95), the server's CPU use from /proc/PID/stat,
// renders/s and encoded frames/s from /metrics (one render fans out to every client, so these
// stay flat as clients grow) and bytes/s per client per tier.
// Small volume and images so a run stays well under 20 s on llvmpipe; every wait is bounded.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include "latency_summary.hpp"
#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace {

namespace v1 = fluocast::v1;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using fluocast::test::WsTestClient;

using fluocast::bench::percentile;

// utime + stime of `pid` in seconds (0 if unreadable).
double cpu_seconds(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');
  if (close == std::string::npos) return 0.0;
  std::istringstream fields(text.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && fields >> field; ++i) {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

struct Peer {
  std::shared_ptr<WsTestClient> client;
  int session = 0;
  bool driver = false;
  std::atomic<int> frames{0};
  std::atomic<std::uint64_t> interactive_bytes{0};
  std::atomic<std::uint64_t> still_bytes{0};
  std::vector<double> latencies_ms;  // driver only
};

// A counter of the server's /metrics (0 when it cannot be read).
double scrape(const fluocast::test::ServerProcess& server, const std::string& name) {
  auto page = fluocast::test::http_get("127.0.0.1", server.port(), "/metrics");
  if (!page.ok()) return 0.0;
  const std::string key = "\n" + name + " ";
  const auto at = page->body.find(key);
  return at == std::string::npos ? 0.0 : std::atof(page->body.c_str() + at + key.size());
}

struct Config {
  std::string name;
  int sessions = 1;
  int clients_per_session = 64;
};

struct Result {
  Config config;
  int clients_joined = 0;
  double seconds = 0;
  double fps_mean = 0, fps_min = 0, fps_max = 0;
  std::vector<double> session_fps;
  double session_fps_spread = 0;
  double latency_median = 0, latency_p95 = 0;
  std::size_t latency_samples = 0;
  double server_cpu_percent = 0;
  double renders_per_s = 0;         // render jobs of all sessions: one render fans out to every client
  double frames_encoded_per_s = 0;
  double interactive_bytes_per_s = 0;  // per client, mean
  double still_bytes_per_s = 0;
};

v1::ClientMessage hello_message(const std::string& id, const std::string& token, int size) {
  v1::ClientMessage m;
  m.set_seq(1);
  m.mutable_hello()->set_session_id(id);
  m.mutable_hello()->set_token(token);
  m.mutable_hello()->set_client_name("load_bench");
  m.mutable_hello()->set_protocol_version(1);
  m.mutable_hello()->mutable_viewport()->set_width(static_cast<std::uint32_t>(size));
  m.mutable_hello()->mutable_viewport()->set_height(static_cast<std::uint32_t>(size));
  return m;
}

std::optional<Result> run(const Config& config, const fluocast::test::ServerProcess& server, int image_size,
                          std::chrono::milliseconds duration) {
  std::vector<std::unique_ptr<Peer>> peers;
  std::vector<v1::Camera> start_cameras;
  for (int s = 0; s < config.sessions; ++s) {
    std::string id, token;
    for (int c = 0; c < config.clients_per_session; ++c) {
      auto connected = WsTestClient::connect("127.0.0.1", server.port());
      if (!connected.ok()) {
        std::cerr << "load_bench: connect: " << connected.error().message << "\n";
        return std::nullopt;
      }
      auto peer = std::make_unique<Peer>();
      peer->client = std::shared_ptr<WsTestClient>(std::move(*connected));
      peer->session = s;
      peer->driver = c == 0;
      peer->client->send(hello_message(id, token, image_size));
      auto welcome = peer->client->receive_until([](const v1::ServerMessage& m) { return m.has_welcome() || m.has_error(); }, 30s);
      if (!welcome || !welcome->has_welcome()) {
        std::cerr << "load_bench: no Welcome (" << (welcome ? welcome->DebugString() : "timeout") << ")\n";
        return std::nullopt;
      }
      if (c == 0) {
        id = welcome->welcome().session_id();
        token = welcome->welcome().token();
        start_cameras.push_back(welcome->welcome().scene().view().camera());
      }
      peers.push_back(std::move(peer));
    }
  }
  std::this_thread::sleep_for(300ms);  // first frames

  std::atomic<bool> running{true};
  const auto cpu_start = cpu_seconds(server.pid());
  const auto t0 = Clock::now();
  std::vector<std::thread> threads;
  for (auto& owned : peers) {
    Peer* peer = owned.get();
    threads.emplace_back([&, peer] {
      std::uint64_t seq = 2;
      std::map<std::uint64_t, Clock::time_point> outstanding;
      auto next_input = Clock::now();
      double yaw = 0.0;
      const v1::Camera start = start_cameras[static_cast<std::size_t>(peer->session)];
      while (running.load()) {
        if (peer->driver && Clock::now() >= next_input) {
          yaw += 0.03;
          const std::uint64_t input = ++seq;
          outstanding[input] = Clock::now();
          if (outstanding.size() > 256) outstanding.erase(outstanding.begin());  // bounded
          peer->client->send(fluocast::test::make_turned_camera(input, start, yaw));
          next_input += 33ms;
        }
        auto m = peer->client->receive(peer->driver ? 5ms : 50ms);
        if (!m || !m->has_frame()) continue;
        peer->frames++;
        (m->frame().tier() == v1::QUALITY_TIER_INTERACTIVE ? peer->interactive_bytes : peer->still_bytes) +=
            m->frame().jpeg().size();
        const auto now = Clock::now();
        for (auto it = outstanding.begin(); it != outstanding.end() && it->first <= m->frame().input_seq();) {
          peer->latencies_ms.push_back(std::chrono::duration<double, std::milli>(now - it->second).count());
          it = outstanding.erase(it);
        }
        peer->client->send(fluocast::test::make_frame_ack(++seq, m->frame()));
      }
    });
  }
  // Count only the steady part: reset the counters after a short warm-up.
  std::this_thread::sleep_for(500ms);
  for (auto& p : peers) {
    p->frames = 0;
    p->interactive_bytes = 0;
    p->still_bytes = 0;
  }
  const double renders_start = scrape(server, "fluocast_renders_submitted_total");
  const double encoded_start = scrape(server, "fluocast_frames_encoded_total");
  const auto measure_start = Clock::now();
  const auto cpu_measure_start = cpu_seconds(server.pid());
  std::this_thread::sleep_for(duration);
  const double seconds = std::chrono::duration<double>(Clock::now() - measure_start).count();
  std::vector<int> frames;
  double interactive_bytes = 0, still_bytes = 0;
  for (auto& p : peers) {
    frames.push_back(p->frames.load());
    interactive_bytes += static_cast<double>(p->interactive_bytes.load());
    still_bytes += static_cast<double>(p->still_bytes.load());
  }
  const double cpu = cpu_seconds(server.pid()) - cpu_measure_start;
  const double renders = scrape(server, "fluocast_renders_submitted_total") - renders_start;
  const double encoded = scrape(server, "fluocast_frames_encoded_total") - encoded_start;
  running = false;
  for (auto& t : threads) t.join();
  (void)cpu_start;
  (void)t0;

  Result r;
  r.config = config;
  r.clients_joined = static_cast<int>(peers.size());
  r.seconds = seconds;
  std::vector<double> fps;
  std::vector<double> per_session(static_cast<std::size_t>(config.sessions), 0.0);
  std::vector<double> latencies;
  for (std::size_t i = 0; i < peers.size(); ++i) {
    const double f = frames[i] / seconds;
    fps.push_back(f);
    per_session[static_cast<std::size_t>(peers[i]->session)] += f / config.clients_per_session;
    if (peers[i]->driver) latencies.insert(latencies.end(), peers[i]->latencies_ms.begin(), peers[i]->latencies_ms.end());
  }
  double sum = 0;
  for (double f : fps) sum += f;
  r.fps_mean = sum / static_cast<double>(fps.size());
  r.fps_min = *std::min_element(fps.begin(), fps.end());
  r.fps_max = *std::max_element(fps.begin(), fps.end());
  r.session_fps = per_session;
  double session_sum = 0;
  for (double f : per_session) session_sum += f;
  const double session_mean = session_sum / static_cast<double>(per_session.size());
  const auto [lo, hi] = std::minmax_element(per_session.begin(), per_session.end());
  r.session_fps_spread = session_mean > 0 ? (*hi - *lo) / session_mean : 0.0;
  r.latency_median = percentile(latencies, 0.5);
  r.latency_p95 = percentile(latencies, 0.95);
  r.latency_samples = latencies.size();
  r.server_cpu_percent = 100.0 * cpu / seconds;
  r.renders_per_s = renders / seconds;
  r.frames_encoded_per_s = encoded / seconds;
  r.interactive_bytes_per_s = interactive_bytes / seconds / static_cast<double>(peers.size());
  r.still_bytes_per_s = still_bytes / seconds / static_cast<double>(peers.size());
  peers.clear();  // closes the connections
  std::this_thread::sleep_for(300ms);  // the server releases them (per-address connection limit)
  return r;
}

std::string json(const Result& r) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(2);
  o << "{\"name\": \"" << r.config.name << "\", \"sessions\": " << r.config.sessions
    << ", \"clients_per_session\": " << r.config.clients_per_session << ", \"clients_joined\": " << r.clients_joined
    << ", \"seconds\": " << r.seconds << ", \"client_fps\": {\"mean\": " << r.fps_mean << ", \"min\": " << r.fps_min
    << ", \"max\": " << r.fps_max << "}, \"session_fps\": [";
  for (std::size_t i = 0; i < r.session_fps.size(); ++i) o << (i ? ", " : "") << r.session_fps[i];
  o << "], \"session_fps_spread\": " << r.session_fps_spread << ", \"driver_input_to_frame_ms\": {\"median\": "
    << r.latency_median << ", \"p95\": " << r.latency_p95 << ", \"samples\": " << r.latency_samples
    << "}, \"server_cpu_percent\": " << r.server_cpu_percent << ", \"renders_per_s\": " << r.renders_per_s
    << ", \"frames_encoded_per_s\": " << r.frames_encoded_per_s << ", \"bytes_per_s_per_client\": {\"interactive\": "
    << r.interactive_bytes_per_s << ", \"still\": " << r.still_bytes_per_s << "}}";
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  std::string binary = FLUOCAST_BINARY;
  std::string out_path;
  std::string demo_size = "32x32x8";
  int image_size = 64;
  double seconds = 3.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--out") out_path = next();
    else if (a == "--binary") binary = next();
    else if (a == "--demo-size") demo_size = next();
    else if (a == "--size") image_size = std::atoi(next().c_str());
    else if (a == "--seconds") seconds = std::atof(next().c_str());
    else {
      std::cerr << "usage: load_bench [--out FILE] [--binary PATH] [--demo-size XxYxZ] [--size N] [--seconds S]\n";
      return 2;
    }
  }
  if (image_size < 8 || image_size > 1024 || !(seconds >= 0.5 && seconds <= 30.0)) {
    std::cerr << "load_bench: --size in [8, 1024], --seconds in [0.5, 30]\n";
    return 2;
  }
  auto server = fluocast::test::ServerProcess::start(
      // 64 clients plus the /metrics scrapes share one address: raise the per-address limit (64).
      binary, {"serve", "--demo", "--demo-size", demo_size, "--port", "0", "--bind", "127.0.0.1",
               "--max-connections-per-address", "256"});
  if (!server.ok()) {
    std::cerr << "load_bench: " << server.error().message << "\n";
    return 1;
  }
  const auto duration = std::chrono::milliseconds(static_cast<int>(seconds * 1000));
  std::vector<Result> results;
  for (const Config& config : {Config{"one_session_1_client", 1, 1}, Config{"one_session_4_clients", 1, 4},
                               Config{"one_session_16_clients", 1, 16}, Config{"one_session_64_clients", 1, 64},
                               Config{"8_sessions_x_4_clients", 8, 4}}) {
    auto r = run(config, **server, image_size, duration);
    if (!r) return 1;
    results.push_back(*r);
  }
  std::ostringstream o;
  o << "{\n  \"bench\": \"net_load\",\n  \"transport\": \"loopback websocket\",\n  \"demo_size\": \"" << demo_size
    << "\",\n  \"viewport\": \"" << image_size << "x" << image_size << "\",\n  \"drag_hz\": 30,\n  \"runs\": [";
  for (std::size_t i = 0; i < results.size(); ++i) o << (i ? ",\n    " : "\n    ") << json(results[i]);
  o << "\n  ]\n}\n";
  const int status = (*server)->stop();
  std::cout << o.str();
  if (!out_path.empty()) std::ofstream(out_path) << o.str();
  if (status != 0) {
    std::cerr << "load_bench: server exit status " << status << "\n";
    return 1;
  }
  return 0;
}
