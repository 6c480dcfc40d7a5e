// Sessions survive restarts (--state-dir): after a clean stop and after kill -9 the same session id
// and token rejoin the saved scene. Also the owner-only share-links API and /metrics.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "server_process.hpp"
#include "expect_join.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
using namespace std::chrono_literals;

std::vector<std::string> serve_args(const std::filesystem::path& state_dir) {
  return {"serve", "--demo", "--demo-size", "32x32x8", "--port", "0", "--bind", "127.0.0.1", "--state-dir",
          state_dir.string()};
}

using Joined = JoinedClient;

Joined join(const ServerProcess& server, const std::string& id = "", const std::string& token = "") {
  return expect_join(server.port(), {id, token, 32, 32});
}

void set_distance(WsTestClient& client, const v1::Welcome& welcome, double distance) {
  v1::ClientMessage camera;
  camera.set_seq(2);
  *camera.mutable_camera() = welcome.scene().view().camera();
  camera.mutable_camera()->set_distance(distance);
  ASSERT_TRUE(client.send(camera));
}

class Persistence : public ::testing::Test {
 protected:
  void SetUp() override {
    state_dir_ = std::filesystem::path(FLUOCAST_TEST_TMP) / ("state-" + std::to_string(::getpid()) + "-" +
                                                             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(state_dir_);
  }
  void TearDown() override { std::filesystem::remove_all(state_dir_); }
  std::filesystem::path state_dir_;
};

TEST_F(Persistence, SessionSurvivesACleanRestart) {
  std::string id, token;
  {
    auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
    ASSERT_TRUE(server.ok()) << server.error().message;
    auto owner = join(**server);
    id = owner.welcome.session_id();
    token = owner.welcome.token();
    set_distance(*owner.client, owner.welcome, 123.0);
    std::this_thread::sleep_for(50ms);
    EXPECT_EQ((*server)->stop(), 0);
  }
  auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
  ASSERT_TRUE(server.ok());
  auto again = join(**server, id, token);
  EXPECT_EQ(again.welcome.session_id(), id);
  EXPECT_EQ(again.welcome.scene().view().camera().distance(), 123.0);
}

TEST_F(Persistence, KillNineLosesAtMostTheDebounceInterval) {
  std::string id, token;
  {
    auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
    ASSERT_TRUE(server.ok());
    auto owner = join(**server);
    id = owner.welcome.session_id();
    token = owner.welcome.token();
    set_distance(*owner.client, owner.welcome, 77.0);
    std::this_thread::sleep_for(1000ms);  // > the 250 ms save delay, with room for a slow disk
    (*server)->kill_hard();
  }
  auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
  ASSERT_TRUE(server.ok());
  auto again = join(**server, id, token);
  EXPECT_EQ(again.welcome.scene().view().camera().distance(), 77.0);
}

TEST_F(Persistence, ShareLinksNeedTheOwnerTokenAndMetricsCount) {
  auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
  ASSERT_TRUE(server.ok());
  auto owner = join(**server);
  const std::string path = "/api/sessions/" + owner.welcome.session_id() + "/links";
  auto links = http_get("127.0.0.1", (*server)->port(), path, {"Authorization: Bearer " + owner.welcome.token()});
  ASSERT_TRUE(links.ok());
  EXPECT_EQ(links->status, 200) << links->body;
  EXPECT_NE(links->body.find("\"viewer\":\"http://127.0.0.1:"), std::string::npos) << links->body;
  EXPECT_NE(links->body.find("?session=" + owner.welcome.session_id() + "&token="), std::string::npos);
  EXPECT_EQ(links->body.find(owner.welcome.token()), std::string::npos) << "the owner token must not be shared";
  EXPECT_EQ(http_get("127.0.0.1", (*server)->port(), path)->status, 401);
  EXPECT_EQ(http_get("127.0.0.1", (*server)->port(), path, {"Authorization: Bearer wrong"})->status, 404);

  // The viewer link's token joins as a viewer, and viewers cannot move the camera.
  const auto token_at = links->body.find("&token=") + 7;
  const std::string viewer_token = links->body.substr(token_at, 32);
  auto viewer = join(**server, owner.welcome.session_id(), viewer_token);
  EXPECT_EQ(viewer.welcome.role(), v1::ROLE_VIEWER);
  EXPECT_EQ(http_get("127.0.0.1", (*server)->port(), path, {"Authorization: Bearer " + viewer_token})->status, 404);
  set_distance(*viewer.client, viewer.welcome, 10.0);
  auto denied = viewer.client->receive_until([](const v1::ServerMessage& m) { return m.has_error(); }, 10s);
  ASSERT_TRUE(denied);
  EXPECT_EQ(denied->error().code(), "permission_denied");

  auto metrics = http_get("127.0.0.1", (*server)->port(), "/metrics");
  ASSERT_TRUE(metrics.ok());
  EXPECT_EQ(metrics->status, 200);
  EXPECT_NE(metrics->body.find("fluocast_sessions 1"), std::string::npos) << metrics->body;
  EXPECT_NE(metrics->body.find("fluocast_clients 2"), std::string::npos) << metrics->body;
  EXPECT_NE(metrics->body.find("# TYPE fluocast_frames_sent_total counter"), std::string::npos);
  // The streamed-brick counters of the render thread (issue #9 p3), next to the session counters.
  for (const char* name : {"fluocast_host_brick_reads_total", "fluocast_host_brick_read_errors_total",
                           "fluocast_host_brick_bytes", "fluocast_host_brick_peak_bytes",
                           "fluocast_brick_loader_requests_total", "fluocast_brick_loader_prefetch_hits_total",
                           "fluocast_brick_loader_drops_total", "fluocast_brick_loader_waits_total",
                           "fluocast_brick_loader_wait_microseconds_total"}) {
    EXPECT_NE(metrics->body.find(std::string("\n") + name + " 0\n"), std::string::npos) << name << "\n" << metrics->body;
  }
  EXPECT_NE(metrics->body.find("# TYPE fluocast_host_brick_peak_bytes gauge"), std::string::npos);
}

}  // namespace
}  // namespace fluocast::test
