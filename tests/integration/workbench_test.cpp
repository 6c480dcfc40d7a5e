// The workbench's server features end to end (issue #7): the real binary on llvmpipe, a WebSocket
// client and plain HTTP GETs. Histograms after Welcome, a probe, a PNG still of the requested
// size fetched once from /api/downloads/TOKEN, a rotation movie as a zip of PNG frames (no ffmpeg
// on PATH here), and a cancelled export.
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
using namespace std::chrono_literals;

std::uint32_t be32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(s[at + i]);
  return v;
}
std::uint16_t le16(const std::string& s, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(s[at]) | (static_cast<unsigned char>(s[at + 1]) << 8));
}

class Workbench : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // PATH without ffmpeg, so the movie is a zip whatever the machine has installed.
    ::setenv("PATH", "/usr/bin:/bin", 1);
    auto server = ServerProcess::start(FLUOCAST_BINARY, {"serve", "--demo", "--demo-size", "48x48x16", "--port", "0",
                                                         "--bind", "127.0.0.1", "--still-delay-ms", "100"});
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(*server).release();
  }
  static void TearDownTestSuite() {
    if (server_ != nullptr) {
      EXPECT_EQ(server_->stop(), 0);
    }
    delete server_;
    server_ = nullptr;
  }

  void SetUp() override {
    ASSERT_NE(server_, nullptr);
    auto c = WsTestClient::connect("127.0.0.1", server_->port());
    ASSERT_TRUE(c.ok()) << c.error().message;
    client_ = std::move(*c);
    v1::ClientMessage hello;
    hello.set_seq(1);
    hello.mutable_hello()->set_client_name("workbench-integration");
    hello.mutable_hello()->set_protocol_version(1);
    hello.mutable_hello()->mutable_viewport()->set_width(80);
    hello.mutable_hello()->mutable_viewport()->set_height(60);
    ASSERT_TRUE(client_->send(hello));
    ASSERT_TRUE(wait_for([](const v1::ServerMessage& m) { return m.has_welcome(); }, 30s));
  }

  // Receives until `match`, acknowledging frames on the way (the server keeps 2 in flight).
  std::optional<v1::ServerMessage> wait_for(const std::function<bool(const v1::ServerMessage&)>& match,
                                            std::chrono::milliseconds timeout) {
    return client_->receive_until(match, timeout, [this](const v1::ServerMessage& m) {
      if (m.has_frame()) client_->send(make_frame_ack(++seq_, m.frame()));
      if (m.has_histogram()) ++histograms_;
    });
  }

  v1::ClientMessage movie(std::uint32_t frames) {
    v1::ClientMessage m;
    m.set_seq(++seq_);
    auto* e = m.mutable_export_movie();
    e->set_kind(v1::MOVIE_KIND_ROTATION);
    e->set_degrees(90.0f);
    e->set_axis(v1::MOVIE_AXIS_Y);
    e->set_frames(frames);
    e->set_fps(10.0f);
    e->set_width(48);
    e->set_height(36);
    return m;
  }

  static ServerProcess* server_;
  std::unique_ptr<WsTestClient> client_;
  std::uint64_t seq_ = 100;
  int histograms_ = 0;
};

ServerProcess* Workbench::server_ = nullptr;

TEST_F(Workbench, HistogramsAndProbe) {
  auto h = wait_for([](const v1::ServerMessage& m) { return m.has_histogram(); }, 30s);
  ASSERT_TRUE(h.has_value());
  EXPECT_EQ(h->histogram().counts_size(), 256);
  EXPECT_EQ(h->histogram().voxels(), 48u * 48u * 16u);
  v1::ClientMessage probe;
  probe.set_seq(++seq_);
  probe.mutable_probe()->set_x(0.5f);
  probe.mutable_probe()->set_y(0.5f);
  ASSERT_TRUE(client_->send(probe));
  auto r = wait_for([](const v1::ServerMessage& m) { return m.has_probe_result() || m.has_error(); }, 30s);
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->has_probe_result()) << r->DebugString();
  EXPECT_TRUE(r->probe_result().hit());
  EXPECT_EQ(r->probe_result().values_size(), 3);
}

TEST_F(Workbench, StillDownloadsOnceAsPngOfTheRequestedSize) {
  v1::ClientMessage m;
  m.set_seq(++seq_);
  m.mutable_request_still()->set_width(200);
  m.mutable_request_still()->set_height(150);
  m.mutable_request_still()->set_format(v1::IMAGE_FORMAT_PNG);
  ASSERT_TRUE(client_->send(m));
  auto still = wait_for([](const v1::ServerMessage& s) { return s.has_still() || s.has_error(); }, 60s);
  ASSERT_TRUE(still.has_value());
  ASSERT_TRUE(still->has_still()) << still->DebugString();
  auto got = http_get("127.0.0.1", server_->port(), still->still().download_url());
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->status, 200);
  EXPECT_EQ(got->content_type, "image/png");
  ASSERT_GT(got->body.size(), 33u);
  EXPECT_EQ(got->body.substr(1, 3), "PNG");
  EXPECT_EQ(be32(got->body, 16), 200u);  // IHDR width
  EXPECT_EQ(be32(got->body, 20), 150u);  // IHDR height
  EXPECT_EQ(got->body.size(), still->still().bytes());
  auto again = http_get("127.0.0.1", server_->port(), still->still().download_url());
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->status, 404) << "one-time";
  auto guessed = http_get("127.0.0.1", server_->port(), "/api/downloads/00000000000000000000000000000000");
  ASSERT_TRUE(guessed.ok());
  EXPECT_EQ(guessed->status, 404);
}

TEST_F(Workbench, RotationMovieIsAZipOfFrames) {
  ASSERT_TRUE(client_->send(movie(4)));
  int progress = 0;
  auto ready = client_->receive_until(
      [](const v1::ServerMessage& s) { return s.has_movie_ready() || s.has_error(); }, 120s,
      [&](const v1::ServerMessage& s) {
        if (s.has_frame()) client_->send(make_frame_ack(++seq_, s.frame()));
        if (s.has_job_progress()) ++progress;
      });
  ASSERT_TRUE(ready.has_value());
  ASSERT_TRUE(ready->has_movie_ready()) << ready->DebugString();
  EXPECT_EQ(ready->movie_ready().format(), "zip");
  EXPECT_GE(progress, 2);
  auto got = http_get("127.0.0.1", server_->port(), ready->movie_ready().download_url());
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->status, 200);
  EXPECT_EQ(got->content_type, "application/zip");
  ASSERT_GT(got->body.size(), 22u);
  const std::string& zip = got->body;
  EXPECT_EQ(le16(zip, zip.size() - 22 + 10), 5u) << "4 frames + movie.txt";
  std::size_t pngs = 0;
  for (std::size_t at = zip.find("frame_0000"); at != std::string::npos; at = zip.find("frame_0000", at + 1)) ++pngs;
  EXPECT_EQ(pngs, 8u);
}

TEST_F(Workbench, CancelledExportEndsWithoutADownload) {
  ASSERT_TRUE(client_->send(movie(2000)));
  auto first = wait_for([](const v1::ServerMessage& s) { return s.has_job_progress() || s.has_error(); }, 60s);
  ASSERT_TRUE(first.has_value());
  ASSERT_TRUE(first->has_job_progress()) << first->DebugString();
  v1::ClientMessage cancel;
  cancel.set_seq(++seq_);
  cancel.mutable_cancel_job()->set_job_id(first->job_progress().job_id());
  ASSERT_TRUE(client_->send(cancel));
  bool ready = false;
  auto final = client_->receive_until(
      [](const v1::ServerMessage& s) {
        return s.has_job_progress() && s.job_progress().state() != v1::JOB_STATE_RUNNING &&
               s.job_progress().state() != v1::JOB_STATE_QUEUED;
      },
      60s,
      [&](const v1::ServerMessage& s) {
        if (s.has_frame()) client_->send(make_frame_ack(++seq_, s.frame()));
        ready = ready || s.has_movie_ready();
      });
  ASSERT_TRUE(final.has_value());
  EXPECT_EQ(final->job_progress().state(), v1::JOB_STATE_CANCELLED);
  EXPECT_FALSE(ready);
}

}  // namespace
}  // namespace fluocast::test
