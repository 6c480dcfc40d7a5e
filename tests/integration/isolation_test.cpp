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
  struct Measurement {
    int alone = 0, beside_stalled = 0;
    long rss_growth_kib = 0;
    std::uint64_t dropped = 0;
    bool healthy = true;
  };
  auto measure = [&] {
    Measurement m;
    const auto metrics_before = http_get("127.0.0.1", (*server)->port(), "/metrics");
    const long rss_before = resident_kib((*server)->pid());
    long rss_peak = rss_before;
    for (int round = 0; round < kRounds; ++round) {
      m.alone += driver.drive(kPhase);
      // Two clients join and never read their sockets again: one silent (no acks, so its window
      // stays full), one acking blindly (so the server keeps writing frames it never reads).
      auto silent = join_session((*server)->port(), {.session_id = welcome.session_id(),
                                                     .token = welcome.token(), .width = 64, .height = 64});
      auto acker = join_session((*server)->port(), {.session_id = welcome.session_id(),
                                                    .token = welcome.token(), .width = 64, .height = 64});
      if (!silent.ok() || !acker.ok()) {
        m.healthy = false;
        return m;
      }
      acker->client->shrink_receive_buffer(4096);
      m.beside_stalled += driver.drive(kPhase, {acker->client.get()});
      rss_peak = std::max(rss_peak, resident_kib((*server)->pid()));
      const auto health = http_get("127.0.0.1", (*server)->port(), "/healthz");
      m.healthy = m.healthy && health.ok() && health->body.find("\"clients\":3") != std::string::npos;
      // Both stalled clients leave before the next "alone" phase (the destructors close the sockets).
    }
    const auto metrics_after = http_get("127.0.0.1", (*server)->port(), "/metrics");
    if (metrics_before.ok() && metrics_after.ok()) {
      m.dropped = counter(metrics_after->body, "fluocast_frames_dropped_total") -
                  counter(metrics_before->body, "fluocast_frames_dropped_total");
    }
    m.rss_growth_kib = rss_peak - rss_before;
    return m;
  };

  // A heavy job beside this test (another GL test, a benchmark) can cost either kind of phase a
  // few frames, so a measurement that misses the bound is repeated, up to three in all; a server
  // that really lets a stalled client slow the others misses it every time.
  Measurement m;
  for (int attempt = 1; attempt <= 3; ++attempt) {
    m = measure();
    std::cout << "attempt " << attempt << ": frames over " << kRounds << " x " << kPhase.count() << " ms: alone "
              << m.alone << ", beside two stalled clients " << m.beside_stalled << "; server RSS growth "
              << m.rss_growth_kib << " KiB; frames dropped for full windows " << m.dropped << "\n";
    ASSERT_TRUE(m.healthy) << "a client could not join, or /healthz did not count the stalled clients";
    EXPECT_GT(m.dropped, 0u) << "the silent clients' windows never filled, so nothing was stalled";
    // Bounded memory: the stalled clients' queues hold at most 2 frames and a bounded control backlog.
    EXPECT_LT(m.rss_growth_kib, 64 * 1024) << "server memory grew while clients were stalled";
    ASSERT_GT(m.alone, kRounds * 20) << "the active client should get a steady stream of frames";
    if (m.beside_stalled * 10 >= m.alone * 9) break;
  }
  EXPECT_GE(m.beside_stalled * 10, m.alone * 9)
      << "a stalled client cut the active client's frame rate by more than 10% in three measurements";
}

}  // namespace
}  // namespace fluocast::test
