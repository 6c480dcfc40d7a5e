// Input-to-frame latency on loopback (issue #2 point 11): the real fluocast binary serves the
// demo; a Beast client plays a camera drag and measures, for every Camera message, the time from
// sending it to receiving the first Frame whose input_seq reflects it. Two patterns:
//   isolated: one input, wait for its frame and the still, next input (the idle-click case);
//   drag:     inputs every 33 ms (a 30 Hz pointer drag), frames acked as they arrive.
// Writes JSON (median, p95, min, max in ms; frames and bytes) to --out or stdout.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "latency_summary.hpp"
#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace {

namespace v1 = fluocast::v1;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

using fluocast::bench::json;
using fluocast::bench::summarize;
using Summary = fluocast::bench::LatencySummary;

}  // namespace

int main(int argc, char** argv) {
  std::string binary = FLUOCAST_BINARY;
  std::string out_path;
  std::string demo_size = "128x128x32";
  int width = 256, height = 256, inputs = 40;
  std::vector<int> client_counts{1, 4};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--out") out_path = next();
    else if (a == "--binary") binary = next();
    else if (a == "--demo-size") demo_size = next();
    else if (a == "--size") {
      const std::string v = next();
      if (std::sscanf(v.c_str(), "%dx%d", &width, &height) != 2 || width < 8 || height < 8 || width > 4096 || height > 4096) {
        std::cerr << "latency_bench: --size WxH with 8..4096\n";
        return 2;
      }
    } else if (a == "--inputs") {
      inputs = std::atoi(next().c_str());
      if (inputs < 2 || inputs > 10000) {
        std::cerr << "latency_bench: --inputs in [2, 10000]\n";
        return 2;
      }
    } else if (a == "--clients") {
      client_counts.clear();
      std::stringstream list(next());
      std::string item;
      while (std::getline(list, item, ',')) {
        const int n = std::atoi(item.c_str());
        if (n < 1 || n > 256) {
          std::cerr << "latency_bench: --clients N[,N...] with 1..256\n";
          return 2;
        }
        client_counts.push_back(n);
      }
      if (client_counts.empty()) client_counts.push_back(1);
    } else {
      std::cerr << "usage: latency_bench [--out FILE] [--binary PATH] [--demo-size XxYxZ] [--size WxH] [--inputs N]"
                   " [--clients 1,4,16]\n";
      return 2;
    }
  }

  auto server = fluocast::test::ServerProcess::start(
      binary, {"serve", "--demo", "--demo-size", demo_size, "--port", "0", "--bind", "127.0.0.1"});
  if (!server.ok()) {
    std::cerr << "latency_bench: " << server.error().message << "\n";
    return 1;
  }
  auto client_result = fluocast::test::WsTestClient::connect("127.0.0.1", (*server)->port());
  if (!client_result.ok()) {
    std::cerr << "latency_bench: " << client_result.error().message << "\n";
    return 1;
  }
  auto& client = *client_result;
  std::uint64_t seq = 1;
  v1::ClientMessage hello;
  hello.set_seq(seq++);
  hello.mutable_hello()->set_client_name("latency_bench");
  hello.mutable_hello()->set_protocol_version(1);
  hello.mutable_hello()->mutable_viewport()->set_width(width);
  hello.mutable_hello()->mutable_viewport()->set_height(height);
  client->send(hello);
  auto welcome = client->receive_until([](const v1::ServerMessage& m) { return m.has_welcome(); }, 60s);
  auto first = client->receive_until([](const v1::ServerMessage& m) { return m.has_frame(); }, 120s);
  if (!welcome || !first) {
    std::cerr << "latency_bench: no Welcome/Frame from the server\n";
    return 1;
  }
  const v1::Camera start = welcome->welcome().scene().view().camera();
  client->send(fluocast::test::make_frame_ack(seq++, first->frame()));

  std::map<std::string, std::vector<double>> render_ms, encode_ms, bytes;
  std::size_t frames = 0;
  auto record = [&](const v1::Frame& f) {
    const std::string tier = f.tier() == v1::QUALITY_TIER_INTERACTIVE ? "interactive" : "still";
    render_ms[tier].push_back(f.render_ms());
    encode_ms[tier].push_back(f.encode_ms());
    bytes[tier].push_back(static_cast<double>(f.jpeg().size()));
    ++frames;
    client->send(fluocast::test::make_frame_ack(seq++, f));
  };

  // Isolated inputs: each one waits for its frame, then for the still that follows.
  std::vector<double> isolated;
  double yaw = 0.0;
  const int isolated_inputs = std::max(2, inputs / 4);
  for (int i = 0; i < isolated_inputs; ++i) {
    yaw += 0.05;
    const std::uint64_t input = seq++;
    const auto sent = Clock::now();
    client->send(fluocast::test::make_turned_camera(input, start, yaw));
    auto frame = client->receive_until(
        [&](const v1::ServerMessage& m) { return m.has_frame() && m.frame().input_seq() >= input; }, 60s,
        [&](const v1::ServerMessage& m) {
          if (m.has_frame()) record(m.frame());
        });
    if (!frame) {
      std::cerr << "latency_bench: no frame for input " << input << "\n";
      return 1;
    }
    isolated.push_back(std::chrono::duration<double, std::milli>(Clock::now() - sent).count());
    record(frame->frame());
    auto still = client->receive_until(
        [](const v1::ServerMessage& m) { return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL; }, 5s,
        [&](const v1::ServerMessage& m) {
          if (m.has_frame()) record(m.frame());
        });
    if (still) record(still->frame());
  }

  // Drag: 30 Hz input from one client while `clients - 1` others in the same session watch and
  // ack; each input's latency ends at the first frame reflecting it (or a later one).
  struct DragResult {
    int clients = 1;
    Summary latency;
    int inputs_sent = 0;
    std::size_t unanswered = 0;
    double driver_fps = 0;
    double watcher_fps_mean = 0;
  };
  std::vector<DragResult> drags;
  for (const int clients : client_counts) {
    std::atomic<bool> watching{true};
    std::vector<std::thread> watchers;
    std::vector<std::atomic<int>> watcher_frames(static_cast<std::size_t>(clients));
    for (int w = 1; w < clients; ++w) {
      auto watcher = fluocast::test::WsTestClient::connect("127.0.0.1", (*server)->port());
      if (!watcher.ok()) {
        std::cerr << "latency_bench: watcher: " << watcher.error().message << "\n";
        return 1;
      }
      v1::ClientMessage join;
      join.set_seq(1);
      join.mutable_hello()->set_session_id(welcome->welcome().session_id());
      join.mutable_hello()->set_token(welcome->welcome().token());
      (*watcher)->send(join);
      watchers.emplace_back([&, w, c = std::shared_ptr<fluocast::test::WsTestClient>(std::move(*watcher))] {
        std::uint64_t watcher_seq = 2;
        while (watching.load()) {
          auto m = c->receive(50ms);
          if (m && m->has_frame()) {
            watcher_frames[static_cast<std::size_t>(w)]++;
            c->send(fluocast::test::make_frame_ack(watcher_seq++, m->frame()));
          }
        }
      });
    }
    std::this_thread::sleep_for(300ms);  // let the watchers join and receive their first frame
    for (auto& f : watcher_frames) f = 0;
    std::vector<double> drag;
    std::map<std::uint64_t, Clock::time_point> outstanding;
    const auto period = 33ms;
    const auto drag_start = Clock::now();
    auto next_input = drag_start;
    int sent_inputs = 0;
    int driver_frames = 0;
    const auto drag_deadline = Clock::now() + 30s;
    while ((sent_inputs < inputs || !outstanding.empty()) && Clock::now() < drag_deadline) {
      if (sent_inputs < inputs && Clock::now() >= next_input) {
        yaw += 0.03;
        const std::uint64_t input = seq++;
        outstanding[input] = Clock::now();
        client->send(fluocast::test::make_turned_camera(input, start, yaw));
        ++sent_inputs;
        next_input += period;
      }
      const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(
          std::max(Clock::duration(1ms), next_input - Clock::now()));
      auto message = client->receive(sent_inputs < inputs ? wait : 2000ms);
      if (!message) {
        if (sent_inputs >= inputs) break;
        continue;
      }
      if (!message->has_frame()) continue;
      const auto now = Clock::now();
      const std::uint64_t reflected = message->frame().input_seq();
      for (auto it = outstanding.begin(); it != outstanding.end() && it->first <= reflected;) {
        drag.push_back(std::chrono::duration<double, std::milli>(now - it->second).count());
        it = outstanding.erase(it);
      }
      ++driver_frames;
      record(message->frame());
    }
    const double seconds = std::chrono::duration<double>(Clock::now() - drag_start).count();
    watching = false;
    for (auto& t : watchers) t.join();
    DragResult r;
    r.clients = clients;
    r.latency = summarize(drag);
    r.inputs_sent = sent_inputs;
    r.unanswered = outstanding.size();
    r.driver_fps = driver_frames / seconds;
    double watcher_total = 0;
    for (std::size_t w = 1; w < watcher_frames.size(); ++w) watcher_total += watcher_frames[w].load();
    r.watcher_fps_mean = clients > 1 ? watcher_total / (clients - 1) / seconds : 0.0;
    drags.push_back(r);
    // Let the still settle before the next configuration.
    client->receive_until([](const v1::ServerMessage&) { return false; }, 400ms, [&](const v1::ServerMessage& m) {
      if (m.has_frame()) record(m.frame());
    });
  }

  std::ostringstream o;
  o << "{\n  \"bench\": \"net_input_to_frame_latency\",\n"
    << "  \"transport\": \"loopback websocket\",\n"
    << "  \"demo_size\": \"" << demo_size << "\",\n"
    << "  \"viewport\": \"" << width << "x" << height << "\",\n"
    << "  \"renderer\": \"" << welcome->welcome().renderer() << "\",\n"
    << "  \"isolated\": " << json(summarize(isolated)) << ",\n"
    << "  \"drag_30hz\": [";
  for (std::size_t i = 0; i < drags.size(); ++i) {
    const auto& d = drags[i];
    o.setf(std::ios::fixed);
    o.precision(2);
    o << (i == 0 ? "\n" : ",\n") << "    {\"clients_in_session\": " << d.clients << ", \"latency\": " << json(d.latency)
      << ", \"inputs_sent\": " << d.inputs_sent << ", \"inputs_unanswered\": " << d.unanswered
      << ", \"driver_frames_per_s\": " << d.driver_fps << ", \"watcher_frames_per_s_mean\": " << d.watcher_fps_mean
      << "}";
  }
  o << "\n  ],\n  \"frames\": " << frames << ",\n  \"per_tier\": {";
  bool first_tier = true;
  for (const auto& [tier, values] : render_ms) {
    o << (first_tier ? "\n" : ",\n") << "    \"" << tier << "\": {\"render\": " << json(summarize(values))
      << ", \"encode\": " << json(summarize(encode_ms[tier])) << ", \"jpeg_bytes_mean\": "
      << static_cast<long>(summarize(bytes[tier]).mean) << "}";
    first_tier = false;
  }
  o << "\n  }\n}\n";
  client.reset();
  const int status = (*server)->stop();
  if (out_path.empty()) {
    std::cout << o.str();
  } else {
    std::ofstream file(out_path);
    file << o.str();
    std::cout << o.str();
  }
  if (status != 0) {
    std::cerr << "latency_bench: server exit status " << status << "\n";
    return 1;
  }
  return 0;
}
