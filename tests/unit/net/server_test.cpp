// The Beast front end in-process, with the fake renderer: HTTP routes, the WebSocket limits and
// that a misbehaving client gets Errors while its connection and session carry on.
#include "net/server.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "core/demo_dataset.hpp"
#include "fake_render_thread.hpp"
#include "ws_test_client.hpp"

namespace fluocast::net {
namespace {

namespace v1 = fluocast::v1;
using namespace std::chrono_literals;

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override { start({}); }
  void TearDown() override { stop(); }

  void start(ServerOptions options) {
    web_root_ = std::filesystem::temp_directory_path() / ("fluocast_net_" + std::to_string(::getpid()));
    std::filesystem::create_directories(web_root_);
    std::ofstream(web_root_ / "index.html") << "<html>net test</html>";
    encoders_ = stream::EncoderPool::start({.threads = 1, .queue_capacity = 8}).value();
    core::DemoOptions demo;
    demo.dims = {16, 16, 8};
    session::SessionDataset dataset;
    dataset.dataset = core::make_demo_dataset(demo);
    dataset.name = "demo";
    dataset.timepoint = *dataset.dataset->timepoint(0);
    session::RegistryOptions registry_options;
    registry_options.session.quality.tier_switching = false;
    registry_ = std::make_unique<session::SessionRegistry>(io_.get_executor(),
                                                           session::SessionServices{&renderer_, encoders_.get(), "t"},
                                                           dataset, registry_options);
    options.port = 0;
    options.web_root = web_root_;
    options.health = {"9.9.9", "surfaceless", "fake vendor", "fake \"renderer\""};
    auto server = Server::start(io_, options, *registry_);
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(*server);
    thread_ = std::thread([this] { io_.run(); });
  }
  void stop() {
    if (server_) server_->stop();
    registry_->close_all();
    io_.stop();
    if (thread_.joinable()) thread_.join();
    server_.reset();
    std::filesystem::remove_all(web_root_);
  }
  std::uint16_t port() const { return server_->port(); }

  std::unique_ptr<test::WsTestClient> joined_client() {
    auto client = test::WsTestClient::connect("127.0.0.1", port());
    EXPECT_TRUE(client.ok());
    if (!client.ok()) return nullptr;
    v1::ClientMessage hello;
    hello.set_seq(1);
    hello.mutable_hello()->mutable_viewport()->set_width(32);
    hello.mutable_hello()->mutable_viewport()->set_height(32);
    (*client)->send(hello);
    EXPECT_TRUE((*client)->receive_until([](const v1::ServerMessage& m) { return m.has_frame(); }, 10s));
    return std::move(*client);
  }

  boost::asio::io_context io_;
  test::FakeRenderThread renderer_{test::FakeRenderThread::Mode::kImmediate};
  std::unique_ptr<stream::EncoderPool> encoders_;
  std::unique_ptr<session::SessionRegistry> registry_;
  std::unique_ptr<Server> server_;
  std::thread thread_;
  std::filesystem::path web_root_;
};

TEST_F(ServerTest, HealthzIsJsonWithEscapedStrings) {
  auto r = test::http_get("127.0.0.1", port(), "/healthz");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->content_type, "application/json");
  EXPECT_NE(r->body.find("\"status\":\"ok\""), std::string::npos);
  EXPECT_NE(r->body.find("\"renderer\":\"fake \\\"renderer\\\"\""), std::string::npos) << r->body;
  EXPECT_NE(r->body.find("\"version\":\"9.9.9\""), std::string::npos);
  EXPECT_NE(r->body.find("\"sessions\":0"), std::string::npos);
  auto client = joined_client();
  auto after = test::http_get("127.0.0.1", port(), "/healthz");
  EXPECT_NE(after->body.find("\"sessions\":1,\"clients\":1"), std::string::npos) << after->body;
}

TEST_F(ServerTest, RoutesAndStatusCodes) {
  EXPECT_EQ(test::http_get("127.0.0.1", port(), "/")->status, 200);
  EXPECT_EQ(test::http_get("127.0.0.1", port(), "/ws")->status, 426);
  EXPECT_EQ(test::http_get("127.0.0.1", port(), "/../x")->status, 403);
  EXPECT_EQ(test::http_get("127.0.0.1", port(), "/%zz")->status, 400);
  EXPECT_EQ(test::http_get("127.0.0.1", port(), "/missing.js")->status, 404);
  EXPECT_FALSE(test::WsTestClient::connect("127.0.0.1", port(), "", "/not-ws").ok());
}

TEST_F(ServerTest, OversizedAndMalformedMessagesGetErrorsAndTheConnectionSurvives) {
  auto client = joined_client();
  ASSERT_TRUE(client);
  auto is_error = [](const v1::ServerMessage& m) { return m.has_error(); };
  ASSERT_TRUE(client->send_bytes(std::string(1 << 20, '\x01')));  // 1 MiB > 64 KiB limit, < 4 MiB close limit
  auto oversized = client->receive_until(is_error, 10s);
  ASSERT_TRUE(oversized);
  EXPECT_EQ(oversized->error().code(), "resource_exhausted");
  ASSERT_TRUE(client->send_bytes("\xff\xff"));
  auto malformed = client->receive_until(is_error, 10s);
  ASSERT_TRUE(malformed);
  EXPECT_EQ(malformed->error().code(), "invalid_argument");
  v1::ClientMessage ping;
  ping.set_seq(3);
  ping.mutable_ping()->set_client_time_ms(5);
  ASSERT_TRUE(client->send(ping));
  EXPECT_TRUE(client->receive_until([](const v1::ServerMessage& m) { return m.has_pong(); }, 10s));
  EXPECT_TRUE(client->is_open());
}

TEST_F(ServerTest, MessagesBeyondTheCloseLimitEndTheConnectionOnly) {
  auto bad = joined_client();
  auto good = joined_client();
  ASSERT_TRUE(bad && good);
  bad->send_bytes(std::string(5 << 20, '\x01'));  // > 4 MiB: the server closes this connection
  EXPECT_FALSE(bad->receive_until([](const v1::ServerMessage&) { return false; }, 5s));
  EXPECT_FALSE(bad->is_open());
  v1::ClientMessage ping;
  ping.mutable_ping()->set_client_time_ms(6);
  ASSERT_TRUE(good->send(ping));
  EXPECT_TRUE(good->receive_until([](const v1::ServerMessage& m) { return m.has_pong(); }, 10s));
}

class LimitedServerTest : public ServerTest {
 protected:
  void SetUp() override {
    ServerOptions options;
    options.max_connections_per_address = 2;
    options.allowed_origins = {"https://viewer.lab"};
    start(options);
  }
};

TEST_F(LimitedServerTest, ConnectionsPerAddressAndOriginAllowList) {
  auto a = test::WsTestClient::connect("127.0.0.1", port());
  auto b = test::WsTestClient::connect("127.0.0.1", port());
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_FALSE(test::WsTestClient::connect("127.0.0.1", port()).ok());  // third from one address
  a->reset();
  std::this_thread::sleep_for(100ms);
  EXPECT_TRUE(test::WsTestClient::connect("127.0.0.1", port(), "https://viewer.lab").ok());
  b->reset();
  std::this_thread::sleep_for(100ms);
  EXPECT_FALSE(test::WsTestClient::connect("127.0.0.1", port(), "https://evil.example").ok());
}

}  // namespace
}  // namespace fluocast::net
