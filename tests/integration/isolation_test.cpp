// A client that stops reading (and acking) must not slow another client of the same session:
// its window fills (2 frames), the rest of its frames are dropped latest-wins, and the render
// loop keeps serving the active client.
#include <chrono>
#include <cmath>
#include <iostream>
#include <thread>

#include <gtest/gtest.h>

#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

v1::ClientMessage hello(const std::string& id = "", const std::string& token = "") {
  v1::ClientMessage m;
  m.set_seq(1);
  m.mutable_hello()->set_session_id(id);
  m.mutable_hello()->set_token(token);
  m.mutable_hello()->mutable_viewport()->set_width(64);
  m.mutable_hello()->mutable_viewport()->set_height(64);
  return m;
}

// Drives `client` with camera input at 30 Hz for `duration`, acking every frame; returns the
// number of frames received.
int drive(WsTestClient& client, const v1::Camera& start, std::uint64_t& seq, double& yaw, Clock::duration duration) {
  int frames = 0;
  const auto end = Clock::now() + duration;
  auto next = Clock::now();
  while (Clock::now() < end) {
    if (Clock::now() >= next) {
      yaw += 0.02;
      v1::ClientMessage camera;
      camera.set_seq(seq++);
      *camera.mutable_camera() = start;
      camera.mutable_camera()->mutable_orientation()->set_w(std::cos(yaw / 2));
      camera.mutable_camera()->mutable_orientation()->set_x(0);
      camera.mutable_camera()->mutable_orientation()->set_y(std::sin(yaw / 2));
      camera.mutable_camera()->mutable_orientation()->set_z(0);
      client.send(camera);
      next += 33ms;
    }
    auto message = client.receive(5ms);
    if (message && message->has_frame()) {
      ++frames;
      v1::ClientMessage ack;
      ack.set_seq(seq++);
      ack.mutable_frame_ack()->set_seq(message->frame().seq());
      client.send(ack);
    }
  }
  return frames;
}

TEST(Isolation, AStalledClientDoesNotStopAnotherClientsFrames) {
  auto server = ServerProcess::start(FLUOCAST_BINARY, {"serve", "--demo", "--demo-size", "32x32x8", "--port", "0",
                                                       "--bind", "127.0.0.1", "--no-adaptive"});
  ASSERT_TRUE(server.ok()) << server.error().message;
  auto active = WsTestClient::connect("127.0.0.1", (*server)->port());
  ASSERT_TRUE(active.ok());
  (*active)->send(hello());
  auto welcome = (*active)->receive_until([](const v1::ServerMessage& m) { return m.has_welcome(); }, 30s);
  ASSERT_TRUE(welcome);
  const auto camera = welcome->welcome().scene().view().camera();
  std::uint64_t seq = 2;
  double yaw = 0;
  const int alone = drive(**active, camera, seq, yaw, 2s);
  ASSERT_GT(alone, 5) << "the active client should get a steady stream of frames";

  // A second client joins the same session and then never reads or acks again.
  auto stalled = WsTestClient::connect("127.0.0.1", (*server)->port());
  ASSERT_TRUE(stalled.ok());
  (*stalled)->send(hello(welcome->welcome().session_id(), welcome->welcome().token()));
  const int with_stalled = drive(**active, camera, seq, yaw, 2s);
  std::cout << "frames in 2 s: alone " << alone << ", beside a stalled client " << with_stalled << "\n";
  // Shared 2-core CI machines are noisy; the design bound is 10%, the test allows 40%.
  EXPECT_GE(with_stalled, alone * 6 / 10);
  auto health = http_get("127.0.0.1", (*server)->port(), "/healthz");
  ASSERT_TRUE(health.ok());
  EXPECT_NE(health->body.find("\"clients\":2"), std::string::npos) << health->body;
}

}  // namespace
}  // namespace fluocast::test
