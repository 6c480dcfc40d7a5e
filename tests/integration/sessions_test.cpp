// Issue #5 over the wire: the real binary, Beast clients. Presence and the client id in Welcome,
// the owner's hand-over, a viewer refused, an independent client whose camera moves only its own
// frames, ClientSettings validation, and the latency histograms in GET /metrics.
#include <gtest/gtest.h>

#include "server_process.hpp"
#include "expect_join.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
using namespace std::chrono_literals;

struct Peer : JoinedClient {
  std::vector<v1::ServerMessage> seen;  // everything received by pump()
  std::uint64_t seq = 10;

  // Receives for `duration`, acking every frame (as a browser does).
  void pump(std::chrono::milliseconds duration) {
    const auto deadline = std::chrono::steady_clock::now() + duration;
    while (std::chrono::steady_clock::now() < deadline) {
      auto m = client->receive(20ms);
      if (!m) continue;
      if (m->has_frame()) client->send(make_frame_ack(++seq, m->frame()));
      seen.push_back(std::move(*m));
    }
  }
  // Pumps until `match` accepts a message received from now on.
  std::optional<v1::ServerMessage> wait_for(const std::function<bool(const v1::ServerMessage&)>& match,
                                            std::chrono::milliseconds timeout = 20s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      auto m = client->receive(20ms);
      if (!m) continue;
      if (m->has_frame()) client->send(make_frame_ack(++seq, m->frame()));
      seen.push_back(*m);
      if (match(*m)) return m;
    }
    return std::nullopt;
  }
  std::size_t count(v1::ServerMessage::MsgCase kind) const {
    std::size_t n = 0;
    for (const auto& m : seen) n += m.msg_case() == kind ? 1 : 0;
    return n;
  }
  bool send(v1::ClientMessage m) {
    m.set_seq(++seq);
    return client->send(m);
  }
};

Peer join(const ServerProcess& server, const std::string& id = "", const std::string& token = "") {
  Peer joined;
  static_cast<JoinedClient&>(joined) = expect_join(server.port(), {id, token, 48, 48, "beast"});
  return joined;
}

std::string viewer_token(const ServerProcess& server, const v1::Welcome& owner) {
  auto links = http_get("127.0.0.1", server.port(), "/api/sessions/" + owner.session_id() + "/links",
                        {"Authorization: Bearer " + owner.token()});
  if (!links.ok() || links->status != 200) return {};
  const auto at = links->body.find("&token=");
  return at == std::string::npos ? std::string() : links->body.substr(at + 7, 32);
}

bool role_is(const v1::ServerMessage& m, std::uint64_t id, v1::Role role) {
  if (!m.has_presence()) return false;
  for (const auto& c : m.presence().clients()) {
    if (c.client_id() == id) return c.role() == role;
  }
  return false;
}

TEST(Sessions, HandOverPresenceIndependentViewsAndHistogramsOverTheWire) {
  auto server = ServerProcess::start(FLUOCAST_BINARY, {"serve", "--demo", "--demo-size", "32x32x8", "--port", "0",
                                                       "--bind", "127.0.0.1", "--still-delay-ms", "50"});
  ASSERT_TRUE(server.ok()) << server.error().message;
  Peer owner = join(**server);
  ASSERT_NE(owner.welcome.client_id(), 0u);
  const std::string token = viewer_token(**server, owner.welcome);
  ASSERT_EQ(token.size(), 32u);
  Peer guest = join(**server, owner.welcome.session_id(), token);
  ASSERT_EQ(guest.welcome.role(), v1::ROLE_VIEWER);
  const std::uint64_t guest_id = guest.welcome.client_id();
  ASSERT_TRUE(owner.wait_for([&](const v1::ServerMessage& m) { return m.has_presence() && m.presence().clients_size() == 2; }));

  // A viewer is refused; after the owner's hand-over the same camera message applies.
  v1::ClientMessage camera;
  *camera.mutable_camera() = owner.welcome.scene().view().camera();
  camera.mutable_camera()->set_distance(owner.welcome.scene().view().camera().distance() * 1.5);
  guest.send(camera);
  auto refused = guest.wait_for([](const v1::ServerMessage& m) { return m.has_error(); });
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->error().code(), "permission_denied");
  v1::ClientMessage grant;
  grant.mutable_grant_control()->set_client_id(guest_id);
  guest.send(grant);  // not the owner
  refused = guest.wait_for([](const v1::ServerMessage& m) { return m.has_error(); });
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->error().code(), "permission_denied");
  owner.send(grant);
  ASSERT_TRUE(guest.wait_for([&](const v1::ServerMessage& m) { return role_is(m, guest_id, v1::ROLE_CONTROLLER); }));
  guest.send(camera);
  ASSERT_TRUE(owner.wait_for([](const v1::ServerMessage& m) { return m.has_scene_state(); }))
      << "the owner learns of the guest's camera";

  // Independent: the guest's camera moves its own frames only.
  v1::ClientMessage follow;
  follow.mutable_set_follow()->set_independent(true);
  guest.send(follow);
  ASSERT_TRUE(owner.wait_for([](const v1::ServerMessage& m) {
    return m.has_presence() && m.presence().independent_views() == 1;
  }));
  guest.pump(300ms);
  owner.pump(300ms);
  const auto owner_states = owner.count(v1::ServerMessage::kSceneState);
  const auto owner_frames = owner.count(v1::ServerMessage::kFrame);
  camera.mutable_camera()->set_distance(owner.welcome.scene().view().camera().distance() * 0.6);
  guest.send(camera);
  const std::uint64_t turned = guest.seq;
  auto own = guest.wait_for([&](const v1::ServerMessage& m) { return m.has_frame() && m.frame().input_seq() == turned; });
  ASSERT_TRUE(own) << "the independent client gets a frame for its own camera";
  owner.pump(800ms);
  EXPECT_EQ(owner.count(v1::ServerMessage::kSceneState), owner_states);
  EXPECT_EQ(owner.count(v1::ServerMessage::kFrame), owner_frames);

  // Bad settings are refused with a code; good ones come back as the effective settings.
  v1::ClientMessage bad;
  bad.mutable_client_settings()->set_frame_budget_ms(0.5);
  guest.send(bad);
  auto invalid = guest.wait_for([](const v1::ServerMessage& m) { return m.has_error(); });
  ASSERT_TRUE(invalid);
  EXPECT_EQ(invalid->error().code(), "invalid_argument");
  v1::ClientMessage good;
  good.mutable_client_settings()->set_still_jpeg_quality(70);
  guest.send(good);
  auto applied = guest.wait_for([](const v1::ServerMessage& m) { return m.has_client_settings(); });
  ASSERT_TRUE(applied);
  EXPECT_EQ(applied->client_settings().still_jpeg_quality(), 70u);

  // The owner's input, acked, lands in the input-to-frame histogram.
  camera.mutable_camera()->set_distance(owner.welcome.scene().view().camera().distance() * 1.2);
  owner.send(camera);
  const std::uint64_t moved = owner.seq;
  ASSERT_TRUE(owner.wait_for([&](const v1::ServerMessage& m) { return m.has_frame() && m.frame().input_seq() == moved; }));
  owner.pump(200ms);
  auto metrics = http_get("127.0.0.1", (*server)->port(), "/metrics");
  ASSERT_TRUE(metrics.ok());
  const std::string& body = metrics->body;
  for (const char* name : {"fluocast_render_ms", "fluocast_encode_ms", "fluocast_input_to_frame_ms", "fluocast_frame_bytes"}) {
    EXPECT_NE(body.find(std::string("# TYPE ") + name + " histogram"), std::string::npos) << name;
    EXPECT_NE(body.find(std::string(name) + "_bucket{le=\"+Inf\"}"), std::string::npos) << name;
  }
  EXPECT_EQ(body.find("fluocast_input_to_frame_ms_count 0\n"), std::string::npos) << body;
  EXPECT_EQ(body.find("fluocast_render_ms_count 0\n"), std::string::npos);
  EXPECT_EQ((*server)->stop(), 0);
}

}  // namespace
}  // namespace fluocast::test
