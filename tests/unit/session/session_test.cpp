#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <turbojpeg.h>

#include "session_test_support.hpp"

namespace fluocast::test {
namespace {

using Kind = v1::ServerMessage::MsgCase;

struct JpegSize {
  int width = 0;
  int height = 0;
};

JpegSize jpeg_size(const std::string& jpeg) {
  tjhandle h = tjInitDecompress();
  int w = 0, ht = 0, sub = 0, cs = 0;
  JpegSize out;
  if (tjDecompressHeader3(h, reinterpret_cast<const unsigned char*>(jpeg.data()), jpeg.size(), &w, &ht, &sub, &cs) == 0) {
    out = {w, ht};
  }
  tjDestroy(h);
  return out;
}

// Hello + first frame; returns the Welcome.
v1::Welcome start_session(SessionHarness& h, TestClient& c, std::uint32_t width = 40, std::uint32_t height = 30) {
  c.send(hello_message(1, "", "", width, height));
  EXPECT_TRUE(h.pump_until([&] { return c.sink->count(Kind::kWelcome) == 1 && h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return c.sink->frames().size() == 1; });
  EXPECT_EQ(c.sink->frames().size(), 1u);
  for (const auto& m : c.sink->messages()) {
    if (m.has_welcome()) return m.welcome();
  }
  return {};
}

TEST(Session, HelloCreatesASessionWithUnguessableTokensAndSendsAFrame) {
  SessionHarness h;
  TestClient c(*h.registry);
  const auto welcome = start_session(h, c, 40, 30);
  EXPECT_EQ(welcome.session_id().size(), 32u);
  EXPECT_EQ(welcome.token().size(), 32u);
  EXPECT_NE(welcome.session_id(), welcome.token());
  EXPECT_EQ(welcome.role(), v1::ROLE_OWNER);
  EXPECT_EQ(welcome.dataset().channel_count(), 3u);
  EXPECT_EQ(welcome.scene().channels_size(), 3);
  EXPECT_EQ(welcome.renderer(), "fake vendor / fake renderer");
  const auto frame = c.sink->frames().front();
  EXPECT_EQ(frame.width(), 40u);
  EXPECT_EQ(frame.height(), 30u);
  EXPECT_EQ(frame.tier(), v1::QUALITY_TIER_STILL);
  EXPECT_EQ(frame.jpeg_quality(), 95u);
  const auto size = jpeg_size(frame.jpeg());
  EXPECT_EQ(size.width, 40);
  EXPECT_EQ(size.height, 30);
  EXPECT_EQ(c.sink->undecodable(), 0);
  EXPECT_EQ(h.registry->session_count(), 1u);

  // A second session gets different ids and tokens.
  TestClient other(*h.registry);
  other.send(hello_message(1));
  ASSERT_TRUE(h.pump_until([&] { return other.sink->count(Kind::kWelcome) == 1; }));
  const auto second = other.sink->messages().front().welcome();
  EXPECT_NE(second.session_id(), welcome.session_id());
  EXPECT_NE(second.token(), welcome.token());
}

TEST(Session, WrongTokenIsRefusedAndTheClientCanRetry) {
  SessionHarness h;
  TestClient owner(*h.registry);
  const auto welcome = start_session(h, owner);

  TestClient guest(*h.registry);
  std::string wrong = welcome.token();
  wrong[0] = wrong[0] == 'a' ? 'b' : 'a';
  guest.send(hello_message(5, welcome.session_id(), wrong));
  ASSERT_TRUE(h.pump_until([&] { return guest.sink->errors().size() == 1; }));
  EXPECT_EQ(guest.sink->errors()[0].code(), "permission_denied");
  EXPECT_EQ(guest.sink->errors()[0].request_seq(), 5u);
  guest.send(hello_message(6, "no-such-session", welcome.token()));
  ASSERT_TRUE(h.pump_until([&] { return guest.sink->errors().size() == 2; }));
  EXPECT_EQ(guest.sink->errors()[1].code(), "permission_denied");
  EXPECT_EQ(guest.sink->count(Kind::kWelcome), 0u);

  // Same connection, right token: joins and immediately gets the current frame (late join).
  guest.send(hello_message(7, welcome.session_id(), welcome.token()));
  ASSERT_TRUE(h.pump_until([&] { return guest.sink->frames().size() == 1; }));
  EXPECT_EQ(guest.sink->count(Kind::kWelcome), 1u);
  EXPECT_EQ(guest.sink->frames()[0].jpeg(), owner.sink->frames()[0].jpeg());
}

TEST(Session, ViewerTokenJoinsButCannotChangeTheScene) {
  SessionHarness h;
  TestClient owner(*h.registry);
  const auto welcome = start_session(h, owner);
  auto session = h.registry->find_by_id(welcome.session_id());
  ASSERT_TRUE(session);
  TestClient viewer(*h.registry);
  viewer.send(hello_message(1, welcome.session_id(), session->tokens().viewer));
  ASSERT_TRUE(h.pump_until([&] { return viewer.sink->count(Kind::kWelcome) == 1; }));
  EXPECT_EQ(viewer.sink->messages()[0].welcome().role(), v1::ROLE_VIEWER);
  const auto submitted = h.renderer.submitted();
  viewer.send(camera_message(2, 0.5));
  ASSERT_TRUE(h.pump_until([&] { return viewer.sink->errors().size() == 1; }));
  EXPECT_EQ(viewer.sink->errors()[0].code(), "permission_denied");
  EXPECT_EQ(h.renderer.submitted(), submitted);
}

TEST(Session, CameraMessagesCoalesceWhileARenderIsInFlight) {
  SessionHarness h;
  TestClient c(*h.registry);
  start_session(h, c);
  c.send(ack_message(2, c.sink->frames()[0].seq()));
  c.send(camera_message(3, 0.1));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  const auto submitted_before = h.renderer.submitted();
  // Nine more cameras while the render of the first is in flight: none may start a render.
  for (int i = 2; i <= 10; ++i) c.send(camera_message(2 + 2 * i, 0.1 * i));
  h.pump_for(std::chrono::milliseconds(20));
  EXPECT_EQ(h.renderer.submitted(), submitted_before);
  h.render_and_deliver([&] { return c.sink->frames().size() == 2 && h.renderer.pending_count() == 1; });
  // Exactly one follow-up render, drawing the newest camera.
  ASSERT_EQ(h.renderer.pending_count(), 1u);
  EXPECT_EQ(h.renderer.submitted(), submitted_before + 1);
  const auto job = h.renderer.peek_pending();
  ASSERT_TRUE(job);
  EXPECT_NEAR(job->scene.view.camera.orientation.y, std::sin(1.0 / 2), 1e-9);
  EXPECT_EQ(c.sink->frames()[1].input_seq(), 3u);
  c.send(ack_message(30, c.sink->frames()[1].seq()));
  h.render_and_deliver([&] { return c.sink->frames().size() == 3; });
  ASSERT_EQ(c.sink->frames().size(), 3u);
  EXPECT_EQ(c.sink->frames()[2].input_seq(), 22u);  // the newest camera's seq
  EXPECT_GT(c.sink->frames()[2].scene_revision(), c.sink->frames()[1].scene_revision());
}

TEST(Session, AtMostTwoUnacknowledgedFramesAndTheNewestIsSentOnAck) {
  SessionHarness h;
  TestClient c(*h.registry);
  start_session(h, c);  // frame 1 in flight
  for (int i = 1; i <= 5; ++i) {
    c.send(camera_message(10 + i, 0.2 * i));
    ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
    const auto encoded_before = h.registry->find_by_id(c.sink->messages()[0].welcome().session_id())->stats().frames_encoded;
    h.render_and_deliver([&] {
      return h.registry->find_by_id(c.sink->messages()[0].welcome().session_id())->stats().frames_encoded ==
             encoded_before + 1;
    });
  }
  h.pump_for(std::chrono::milliseconds(10));
  auto frames = c.sink->frames();
  ASSERT_EQ(frames.size(), 2u);  // the window is full; the rest waits
  EXPECT_EQ(frames[1].input_seq(), 11u);
  // Acking the newest received frame releases exactly one: the newest rendered (latest wins).
  c.send(ack_message(20, frames[1].seq()));
  ASSERT_TRUE(h.pump_until([&] { return c.sink->frames().size() == 3; }));
  h.pump_for(std::chrono::milliseconds(10));
  frames = c.sink->frames();
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[2].input_seq(), 15u);
  auto session = h.registry->find_by_id(c.sink->messages()[0].welcome().session_id());
  EXPECT_EQ(session->stats().frames_superseded, 3u);  // 12 -> 13 -> 14 -> 15
}

TEST(Session, InvalidParametersGetAnErrorAndLeaveTheSceneUnchanged) {
  SessionHarness h;
  TestClient c(*h.registry);
  const auto welcome = start_session(h, c);
  const auto submitted = h.renderer.submitted();

  auto nan_distance = camera_message(2, 0.3);
  nan_distance.mutable_camera()->set_distance(std::numeric_limits<double>::quiet_NaN());
  c.send(nan_distance);
  auto bad_quaternion = camera_message(3, 0.3);
  bad_quaternion.mutable_camera()->mutable_orientation()->set_w(2.0);
  c.send(bad_quaternion);
  v1::ClientMessage bad_gamma;
  bad_gamma.set_seq(4);
  bad_gamma.mutable_set_channel_params()->set_channel_index(0);
  bad_gamma.mutable_set_channel_params()->mutable_params()->set_gamma(0.0f);
  c.send(bad_gamma);
  v1::ClientMessage bad_channel;
  bad_channel.set_seq(5);
  bad_channel.mutable_set_channel_params()->set_channel_index(99);
  c.send(bad_channel);
  auto bad_view = camera_message(6, 0.3);
  bad_view.mutable_camera()->set_view_id(7);
  c.send(bad_view);
  v1::ClientMessage zero_viewport;
  zero_viewport.set_seq(7);
  zero_viewport.mutable_viewport()->set_width(0);
  zero_viewport.mutable_viewport()->set_height(10);
  c.send(zero_viewport);

  ASSERT_TRUE(h.pump_until([&] { return c.sink->errors().size() == 6; }));
  const auto errors = c.sink->errors();
  EXPECT_EQ(errors[0].code(), "invalid_argument");
  EXPECT_EQ(errors[0].request_seq(), 2u);
  EXPECT_NE(errors[0].message().find("distance"), std::string::npos);
  EXPECT_EQ(errors[1].code(), "invalid_argument");
  EXPECT_EQ(errors[2].code(), "invalid_argument");
  EXPECT_NE(errors[2].message().find("gamma"), std::string::npos);
  EXPECT_EQ(errors[3].code(), "not_found");
  EXPECT_EQ(errors[4].code(), "not_found");
  EXPECT_EQ(errors[5].code(), "invalid_argument");
  EXPECT_EQ(errors[5].request_seq(), 7u);
  h.pump_for(std::chrono::milliseconds(10));
  EXPECT_EQ(h.renderer.submitted(), submitted);  // nothing changed, nothing rendered

  // The scene a late joiner sees still has the original revision and camera.
  TestClient late(*h.registry);
  late.send(hello_message(1, welcome.session_id(), welcome.token()));
  ASSERT_TRUE(h.pump_until([&] { return late.sink->count(Kind::kWelcome) == 1; }));
  const auto scene = late.sink->messages()[0].welcome().scene();
  EXPECT_EQ(scene.revision(), welcome.scene().revision());
  EXPECT_EQ(scene.view().camera().distance(), welcome.scene().view().camera().distance());

  // A valid change after the errors still works.
  c.send(ack_message(8, c.sink->frames()[0].seq()));
  c.send(camera_message(9, 0.3));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
}

TEST(Session, IdenticalFramesAreNotResent) {
  SessionHarness h;
  TestClient c(*h.registry);
  const auto welcome = start_session(h, c);
  auto session = h.registry->find_by_id(welcome.session_id());
  c.send(ack_message(2, c.sink->frames()[0].seq()));
  c.send(camera_message(3, 0.4));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return c.sink->frames().size() == 2; });
  c.send(ack_message(4, c.sink->frames()[1].seq()));
  // The fake's picture ignores the target: a new scene, the same bytes.
  c.send(camera_message(5, 0.4, 3.0));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return session->stats().duplicate_frames == 1; });
  EXPECT_EQ(session->stats().duplicate_frames, 1u);
  EXPECT_EQ(c.sink->frames().size(), 2u);
}

TEST(Session, ViewportSetsTheRenderSizeWithinTheCap) {
  auto options = quiet_options();
  options.max_render_size = 100;
  SessionHarness h(options);
  TestClient c(*h.registry);
  start_session(h, c, 40, 30);
  c.send(ack_message(2, c.sink->frames()[0].seq()));
  v1::ClientMessage viewport;
  viewport.set_seq(3);
  viewport.mutable_viewport()->set_width(400);
  viewport.mutable_viewport()->set_height(200);
  c.send(viewport);
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  auto job = h.renderer.peek_pending();
  EXPECT_EQ(job->width, 100);  // scaled down, aspect kept
  EXPECT_EQ(job->height, 50);
  h.render_and_deliver([&] { return c.sink->frames().size() == 2; });
  EXPECT_EQ(c.sink->frames()[1].width(), 100u);
  viewport.set_seq(4);
  viewport.mutable_viewport()->set_width(20000);
  c.send(viewport);
  ASSERT_TRUE(h.pump_until([&] { return c.sink->errors().size() == 1; }));
  EXPECT_EQ(c.sink->errors()[0].code(), "invalid_argument");
}

TEST(Session, StillTierFollowsTheInteractiveTierAfterTheIdleDelay) {
  auto options = quiet_options();
  options.quality.tier_switching = true;
  options.quality.still_delay = std::chrono::milliseconds(30);
  SessionHarness h(options);
  TestClient c(*h.registry);
  start_session(h, c);
  c.send(ack_message(2, c.sink->frames()[0].seq()));
  c.send(camera_message(3, 0.6));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  const float full_step = core::ViewParams{}.sample_distance_voxels;
  EXPECT_FLOAT_EQ(h.renderer.peek_pending()->scene.view.sample_distance_voxels, 2.0f * full_step);
  h.render_and_deliver([&] { return c.sink->frames().size() == 2; });
  ASSERT_EQ(c.sink->frames().size(), 2u);
  const auto interactive = c.sink->frames()[1];
  EXPECT_EQ(interactive.tier(), v1::QUALITY_TIER_INTERACTIVE);
  EXPECT_EQ(interactive.jpeg_quality(), 70u);
  c.send(ack_message(4, interactive.seq()));
  // After the idle delay the session renders the still without any input.
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  EXPECT_FLOAT_EQ(h.renderer.peek_pending()->scene.view.sample_distance_voxels, full_step);
  h.render_and_deliver([&] { return c.sink->frames().size() == 3; });
  ASSERT_EQ(c.sink->frames().size(), 3u);
  const auto still = c.sink->frames()[2];
  EXPECT_EQ(still.tier(), v1::QUALITY_TIER_STILL);
  EXPECT_EQ(still.jpeg_quality(), 95u);
  EXPECT_EQ(still.scene_revision(), interactive.scene_revision());
  EXPECT_EQ(still.input_seq(), 3u);
}

TEST(Session, FramesFanOutToEveryClientOfTheSession) {
  SessionHarness h;
  TestClient a(*h.registry);
  const auto welcome = start_session(h, a);
  TestClient b(*h.registry);
  b.send(hello_message(1, welcome.session_id(), welcome.token()));
  ASSERT_TRUE(h.pump_until([&] { return b.sink->frames().size() == 1; }));
  a.send(ack_message(2, a.sink->frames()[0].seq()));
  b.send(ack_message(2, b.sink->frames()[0].seq()));
  a.send(camera_message(3, 0.7));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  const auto submitted = h.renderer.submitted();
  h.render_and_deliver([&] { return a.sink->frames().size() == 2 && b.sink->frames().size() == 2; });
  EXPECT_EQ(h.renderer.submitted(), submitted);  // one render for both
  EXPECT_EQ(a.sink->frames()[1].jpeg(), b.sink->frames()[1].jpeg());
  EXPECT_EQ(a.sink->frames()[1].input_seq(), 3u);  // a's input
  EXPECT_EQ(b.sink->frames()[1].input_seq(), 0u);  // b sent none
  EXPECT_EQ(b.sink->count(Kind::kSceneState), 1u);  // b learns of a's change
}

TEST(Client, MalformedAndEarlyMessagesGetErrorsAndTheClientStaysUsable) {
  SessionHarness h;
  TestClient c(*h.registry);
  c.client->on_message(std::string("\xff\xff\xff garbage", 12));
  c.client->on_message("");  // an empty envelope
  c.send(camera_message(3, 0.1));  // before Hello
  c.client->on_oversized(1 << 20, 65536);
  c.client->on_text_message();
  ASSERT_EQ(c.sink->errors().size(), 5u);
  EXPECT_EQ(c.sink->errors()[0].code(), "invalid_argument");
  EXPECT_EQ(c.sink->errors()[1].code(), "invalid_argument");
  EXPECT_EQ(c.sink->errors()[2].code(), "permission_denied");
  EXPECT_EQ(c.sink->errors()[3].code(), "resource_exhausted");
  EXPECT_EQ(c.sink->errors()[4].code(), "invalid_argument");
  v1::ClientMessage ping;
  ping.set_seq(4);
  ping.mutable_ping()->set_client_time_ms(1234);
  c.send(ping);
  ASSERT_EQ(c.sink->count(Kind::kPong), 1u);
  auto future = hello_message(5);
  future.mutable_hello()->set_protocol_version(99);
  c.send(future);
  EXPECT_EQ(c.sink->errors().back().code(), "unsupported");
  start_session(h, c);
  EXPECT_EQ(h.registry->session_count(), 1u);
}

TEST(Client, FloodingIsRateLimited) {
  SessionHarness h;
  auto sink = std::make_shared<RecordingSink>();
  session::Client client(*h.registry, sink, session::ClientLimits{.messages_per_second = 10, .message_burst = 5});
  v1::ClientMessage ping;
  ping.mutable_ping();
  std::string bytes;
  ping.SerializeToString(&bytes);
  for (int i = 0; i < 50; ++i) client.on_message(bytes);
  EXPECT_EQ(sink->count(Kind::kPong), 5u);
  EXPECT_EQ(sink->errors().size(), 1u);  // one notice, not one per dropped message
  EXPECT_EQ(sink->errors()[0].code(), "resource_exhausted");
}

}  // namespace
}  // namespace fluocast::test
