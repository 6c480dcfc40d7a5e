// A client that stops reading its socket must not slow another client of the same session: its
// window fills (2 frames), the rest of its frames are dropped latest-wins, its control backlog is
// bounded, and the render loop keeps serving the active client (issue #5 p8: at most 10% fewer
// frames, server memory bounded).
//
// The machine running this is shared and noisy, so the phases alternate (alone, beside a stalled
// client, alone, ...) and the totals are compared: load that comes and goes hits both kinds of
// phase alike. The active client is paced by its 30 Hz input, so its frame rate measures how
// promptly the server answers input, not how fast llvmpipe renders.
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

struct Driver {
  WsTestClient& client;
  v1::Camera start;
  std::uint64_t seq = 2;
  double yaw = 0;

  // Camera input at 30 Hz for `duration`, acking every frame; returns the frames received. Each
  // `stalled` client that acks blindly is sent a cumulative ack per tick without ever reading, so
  // the server keeps writing into its full socket.
  int drive(Clock::duration duration, const std::vector<WsTestClient*>& blind_ackers = {}) {
    int frames = 0;
    const auto end = Clock::now() + duration;
    auto next = Clock::now();
    std::uint64_t blind_seq = 1000;
    while (Clock::now() < end) {
      if (Clock::now() >= next) {
        yaw += 0.02;
        client.send(make_turned_camera(seq++, start, yaw));
        for (auto* stalled : blind_ackers) {
          v1::ClientMessage ack;
          ack.set_seq(blind_seq++);
          ack.mutable_frame_ack()->set_seq(std::numeric_limits<std::uint64_t>::max());
          stalled->send(ack);
        }
        next += 33ms;
      }
      auto message = client.receive(5ms);
      if (message && message->has_frame()) {
        ++frames;
        client.send(make_frame_ack(seq++, message->frame()));
      }
    }
    return frames;
  }
};

std::uint64_t counter(const std::string& metrics, const std::string& name) {
  const auto at = metrics.find("\n" + name + " ");
  return at == std::string::npos ? 0 : std::stoull(metrics.substr(at + name.size() + 2));
}

long resident_kib(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

TEST(Isolation, AStalledClientCutsAnotherClientsFrameRateByAtMostTenPercent) {
  auto server = ServerProcess::start(FLUOCAST_BINARY, {"serve", "--demo", "--demo-size", "32x32x8", "--port", "0",
                                                       "--bind", "127.0.0.1", "--no-adaptive"});
  ASSERT_TRUE(server.ok()) << server.error().message;
  auto active = join_session((*server)->port(), {.width = 64, .height = 64});
  ASSERT_TRUE(active.ok()) << active.error().message;
  const auto& welcome = active->welcome;
  Driver driver{*active->client, welcome.scene().view().camera()};
  driver.drive(500ms);  // warm-up: first render, encoder start

  constexpr int kRounds = 4;
  constexpr auto kPhase = 1500ms;
  int alone = 0, beside_stalled = 0;
  auto metrics_before = http_get("127.0.0.1", (*server)->port(), "/metrics");
  ASSERT_TRUE(metrics_before.ok());
  long rss_before_stalls = resident_kib((*server)->pid());
  long rss_peak = rss_before_stalls;
  for (int round = 0; round < kRounds; ++round) {
    alone += driver.drive(kPhase);
    // Two clients join and never read their sockets again: one silent (no acks, so its window
    // stays full), one acking blindly (so the server keeps writing frames it never reads).
    auto silent = join_session((*server)->port(),
                               {.session_id = welcome.session_id(), .token = welcome.token(), .width = 64, .height = 64});
    ASSERT_TRUE(silent.ok()) << silent.error().message;
    auto acker = join_session((*server)->port(),
                              {.session_id = welcome.session_id(), .token = welcome.token(), .width = 64, .height = 64});
    ASSERT_TRUE(acker.ok()) << acker.error().message;
    acker->client->shrink_receive_buffer(4096);
    beside_stalled += driver.drive(kPhase, {acker->client.get()});
    rss_peak = std::max(rss_peak, resident_kib((*server)->pid()));
    auto health = http_get("127.0.0.1", (*server)->port(), "/healthz");
    ASSERT_TRUE(health.ok());
    EXPECT_NE(health->body.find("\"clients\":3"), std::string::npos) << health->body;
    // Both stalled clients leave before the next "alone" phase (the destructor closes the socket).
  }
  auto metrics_after = http_get("127.0.0.1", (*server)->port(), "/metrics");
  ASSERT_TRUE(metrics_after.ok());
  const auto dropped = counter(metrics_after->body, "fluocast_frames_dropped_total") -
                       counter(metrics_before->body, "fluocast_frames_dropped_total");
  std::cout << "frames over " << kRounds << " x " << kPhase.count() << " ms: alone " << alone
            << ", beside two stalled clients " << beside_stalled << "; server RSS " << rss_before_stalls << " -> "
            << rss_peak << " KiB; frames dropped for full windows " << dropped << "\n";
  EXPECT_GT(dropped, 0u) << "the silent clients' windows never filled, so nothing was stalled";
  ASSERT_GT(alone, kRounds * 20) << "the active client should get a steady stream of frames";
  EXPECT_GE(beside_stalled * 10, alone * 9) << "a stalled client cut the active client's frame rate by more than 10%";
  // Bounded memory: the stalled clients' queues hold at most 2 frames and a bounded control backlog.
  EXPECT_LT(rss_peak - rss_before_stalls, 64 * 1024) << "server memory grew while clients were stalled";
}

}  // namespace
}  // namespace fluocast::test
