// End to end over loopback: the real fluocast binary with the demo dataset, a Beast WebSocket
// client that says Hello, receives a decodable JPEG Frame of the requested size, turns the camera
// and receives a different frame; plus HTTP (healthz, static files, traversal) and bad messages.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <turbojpeg.h>

#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
using namespace std::chrono_literals;

struct Decoded {
  int width = 0;
  int height = 0;
  std::vector<unsigned char> rgb;
};

std::optional<Decoded> decode(const std::string& jpeg) {
  tjhandle h = tjInitDecompress();
  if (h == nullptr) return std::nullopt;
  Decoded d;
  int sub = 0, cs = 0;
  const auto* src = reinterpret_cast<const unsigned char*>(jpeg.data());
  bool ok = tjDecompressHeader3(h, src, jpeg.size(), &d.width, &d.height, &sub, &cs) == 0;
  if (ok) {
    d.rgb.resize(static_cast<std::size_t>(d.width) * d.height * 3);
    ok = tjDecompress2(h, src, jpeg.size(), d.rgb.data(), d.width, 0, d.height, TJPF_RGB, 0) == 0;
  }
  tjDestroy(h);
  if (!ok) return std::nullopt;
  return d;
}

double mean_abs_difference(const Decoded& a, const Decoded& b) {
  if (a.rgb.size() != b.rgb.size()) return 255.0;
  double sum = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) sum += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
  return sum / static_cast<double>(a.rgb.size());
}

int lit_pixels(const Decoded& d) {
  int lit = 0;
  for (std::size_t i = 0; i + 2 < d.rgb.size(); i += 3) lit += (d.rgb[i] + d.rgb[i + 1] + d.rgb[i + 2]) > 30 ? 1 : 0;
  return lit;
}

class Streaming : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    web_root_ = std::filesystem::path(FLUOCAST_TEST_TMP) / "web-root";
    std::filesystem::create_directories(web_root_ / "assets");
    std::ofstream(web_root_ / "index.html") << "<!doctype html><title>fluocast test</title>";
    std::ofstream(web_root_ / "assets" / "app.js") << "console.log('fluocast');";
    std::ofstream(std::filesystem::path(FLUOCAST_TEST_TMP) / "secret.txt") << "outside the web root";
    auto server = ServerProcess::start(FLUOCAST_BINARY, {"serve", "--demo", "--demo-size", "64x64x16", "--port", "0",
                                                         "--bind", "127.0.0.1", "--web-root", web_root_.string(),
                                                         "--still-delay-ms", "100"});
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(*server).release();
  }
  static void TearDownTestSuite() {
    if (server_ != nullptr) {
      EXPECT_EQ(server_->stop(), 0);  // clean shutdown on SIGTERM
    }
    delete server_;
    server_ = nullptr;
  }
  void SetUp() override { ASSERT_NE(server_, nullptr); }

  static std::unique_ptr<WsTestClient> connect() {
    auto client = WsTestClient::connect("127.0.0.1", server_->port());
    EXPECT_TRUE(client.ok()) << client.error().message;
    return client.ok() ? std::move(*client) : nullptr;
  }

  static ServerProcess* server_;
  static std::filesystem::path web_root_;
};

ServerProcess* Streaming::server_ = nullptr;
std::filesystem::path Streaming::web_root_;

v1::ClientMessage hello(std::uint64_t seq, const std::string& id = "", const std::string& token = "") {
  v1::ClientMessage m;
  m.set_seq(seq);
  m.mutable_hello()->set_session_id(id);
  m.mutable_hello()->set_token(token);
  m.mutable_hello()->set_client_name("integration");
  m.mutable_hello()->set_protocol_version(1);
  m.mutable_hello()->mutable_viewport()->set_width(96);
  m.mutable_hello()->mutable_viewport()->set_height(64);
  return m;
}

TEST_F(Streaming, HealthzReportsOkAndTheRenderer) {
  auto r = http_get("127.0.0.1", server_->port(), "/healthz");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->content_type, "application/json");
  EXPECT_NE(r->body.find("\"status\":\"ok\""), std::string::npos) << r->body;
  EXPECT_NE(r->body.find("\"renderer\":\""), std::string::npos);
  EXPECT_NE(r->body.find("\"platform\":\""), std::string::npos);
}

TEST_F(Streaming, ServesTheWebClientAndNeverEscapesItsFolder) {
  auto index = http_get("127.0.0.1", server_->port(), "/");
  ASSERT_TRUE(index.ok());
  EXPECT_EQ(index->status, 200);
  EXPECT_EQ(index->content_type, "text/html; charset=utf-8");
  EXPECT_NE(index->body.find("fluocast test"), std::string::npos);
  auto js = http_get("127.0.0.1", server_->port(), "/assets/app.js?v=3");
  ASSERT_TRUE(js.ok());
  EXPECT_EQ(js->status, 200);
  EXPECT_EQ(js->content_type, "text/javascript; charset=utf-8");
  auto route = http_get("127.0.0.1", server_->port(), "/some/client/route");
  ASSERT_TRUE(route.ok());
  EXPECT_EQ(route->status, 200);  // SPA fallback
  for (const char* target : {"/../secret.txt", "/assets/../../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E%2Fsecret.txt",
                             "/..%2fsecret.txt", "/assets/..%5c..%5csecret.txt", "//etc/passwd/../../secret.txt"}) {
    auto r = http_get("127.0.0.1", server_->port(), target);
    ASSERT_TRUE(r.ok()) << target;
    EXPECT_TRUE(r->status == 403 || r->status == 400 || r->status == 404) << target << " -> " << r->status;
    EXPECT_EQ(r->body.find("outside the web root"), std::string::npos) << target;
  }
  auto missing = http_get("127.0.0.1", server_->port(), "/assets/missing.js");
  ASSERT_TRUE(missing.ok());
  EXPECT_EQ(missing->status, 404);
}

TEST_F(Streaming, HelloFrameCameraChangeDifferentFrame) {
  auto client = connect();
  ASSERT_TRUE(client);
  ASSERT_TRUE(client->send(hello(1)));
  auto welcome = client->receive_until([](const v1::ServerMessage& m) { return m.has_welcome(); }, 30s);
  ASSERT_TRUE(welcome) << "no Welcome";
  EXPECT_EQ(welcome->welcome().session_id().size(), 32u);
  EXPECT_EQ(welcome->welcome().role(), v1::ROLE_OWNER);
  EXPECT_FALSE(welcome->welcome().renderer().empty());
  EXPECT_EQ(welcome->welcome().dataset().size_x(), 64u);

  auto first = client->receive_until([](const v1::ServerMessage& m) { return m.has_frame(); }, 60s);
  ASSERT_TRUE(first) << "no Frame";
  const auto& frame = first->frame();
  EXPECT_EQ(frame.width(), 96u);
  EXPECT_EQ(frame.height(), 64u);
  EXPECT_EQ(frame.tier(), v1::QUALITY_TIER_STILL);
  EXPECT_GT(frame.render_ms(), 0.0f);
  auto image = decode(frame.jpeg());
  ASSERT_TRUE(image) << "Frame.jpeg is not a JPEG";
  EXPECT_EQ(image->width, 96);
  EXPECT_EQ(image->height, 64);
  EXPECT_GT(lit_pixels(*image), 96 * 64 / 20) << "the demo volume should cover part of the view";
  ASSERT_TRUE(client->send(make_frame_ack(2, frame)));

  ASSERT_TRUE(client->send(make_turned_camera(3, welcome->welcome().scene().view().camera(), 0.9)));
  auto turned = client->receive_until(
      [](const v1::ServerMessage& m) { return m.has_frame() && m.frame().input_seq() >= 3; }, 60s,
      [&](const v1::ServerMessage& m) {
        if (m.has_frame()) client->send(make_frame_ack(2, m.frame()));
      });
  ASSERT_TRUE(turned) << "no frame reflecting the camera change";
  EXPECT_GT(turned->frame().scene_revision(), frame.scene_revision());
  EXPECT_NE(turned->frame().jpeg(), frame.jpeg());
  auto turned_image = decode(turned->frame().jpeg());
  ASSERT_TRUE(turned_image);
  if (turned_image->width == image->width && turned_image->height == image->height) {
    EXPECT_GT(mean_abs_difference(*image, *turned_image), 1.0);
  }
}

TEST_F(Streaming, BadMessagesGetErrorsAndTheSessionSurvives) {
  auto owner = connect();
  ASSERT_TRUE(owner);
  ASSERT_TRUE(owner->send(hello(1)));
  auto welcome = owner->receive_until([](const v1::ServerMessage& m) { return m.has_welcome(); }, 30s);
  ASSERT_TRUE(welcome);
  auto first = owner->receive_until([](const v1::ServerMessage& m) { return m.has_frame(); }, 60s);
  ASSERT_TRUE(first);

  auto is_error = [](const v1::ServerMessage& m) { return m.has_error(); };
  ASSERT_TRUE(owner->send_bytes(std::string("\x0a\xff\xff\xff\xff garbage", 15)));
  auto malformed = owner->receive_until(is_error, 10s);
  ASSERT_TRUE(malformed);
  EXPECT_EQ(malformed->error().code(), "invalid_argument");
  ASSERT_TRUE(owner->send_bytes(std::string(200 * 1024, 'x')));  // over the 64 KiB message limit
  auto oversized = owner->receive_until(is_error, 10s);
  ASSERT_TRUE(oversized);
  EXPECT_EQ(oversized->error().code(), "resource_exhausted");
  ASSERT_TRUE(owner->send_bytes("hello as text", false));
  auto text = owner->receive_until(is_error, 10s);
  ASSERT_TRUE(text);
  EXPECT_EQ(text->error().code(), "invalid_argument");

  // Still connected and in the session: ping answers, and a second client can join with the token.
  v1::ClientMessage ping;
  ping.set_seq(9);
  ping.mutable_ping()->set_client_time_ms(77);
  ASSERT_TRUE(owner->send(ping));
  auto pong = owner->receive_until([](const v1::ServerMessage& m) { return m.has_pong(); }, 10s);
  ASSERT_TRUE(pong);
  EXPECT_EQ(pong->pong().client_time_ms(), 77u);

  auto guest = connect();
  ASSERT_TRUE(guest);
  ASSERT_TRUE(guest->send(hello(1, welcome->welcome().session_id(), "wrong-token")));
  auto refused = guest->receive_until(is_error, 10s);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->error().code(), "permission_denied");
  ASSERT_TRUE(guest->send(hello(2, welcome->welcome().session_id(), welcome->welcome().token())));
  auto joined = guest->receive_until([](const v1::ServerMessage& m) { return m.has_frame(); }, 30s);
  ASSERT_TRUE(joined) << "a late joiner gets the current frame";
  EXPECT_TRUE(guest->is_open());
  auto health = http_get("127.0.0.1", server_->port(), "/healthz");
  ASSERT_TRUE(health.ok());
  EXPECT_EQ(health->status, 200);
}

TEST_F(Streaming, ForeignOriginsCannotOpenTheWebSocket) {
  auto foreign = WsTestClient::connect("127.0.0.1", server_->port(), "http://evil.example");
  EXPECT_FALSE(foreign.ok());
  auto same = WsTestClient::connect("127.0.0.1", server_->port(),
                                    "http://127.0.0.1:" + std::to_string(server_->port()));
  EXPECT_TRUE(same.ok());
}

}  // namespace
}  // namespace fluocast::test
