// Issue #5 session control: hand-over of control, the presenter, presence, follow / independent
// views, client quality settings and the latency histograms, driven through session::Client with
// the manual fake renderer.
#include <cmath>

#include <gtest/gtest.h>

#include "session/metrics.hpp"
#include "session_test_support.hpp"

namespace fluocast::test {
namespace {

using Kind = v1::ServerMessage::MsgCase;
constexpr std::uint64_t kIndependentKeyBit = std::uint64_t{1} << 63;

v1::Welcome welcome_of(const RecordingSink& sink) {
  for (const auto& m : sink.messages()) {
    if (m.has_welcome()) return m.welcome();
  }
  return {};
}

std::optional<v1::PresenceList> last_presence(const RecordingSink& sink) {
  std::optional<v1::PresenceList> out;
  for (const auto& m : sink.messages()) {
    if (m.has_presence()) out = m.presence();
  }
  return out;
}

std::optional<v1::ClientSettings> last_settings(const RecordingSink& sink) {
  std::optional<v1::ClientSettings> out;
  for (const auto& m : sink.messages()) {
    if (m.has_client_settings()) out = m.client_settings();
  }
  return out;
}

const v1::Presence* entry_for(const v1::PresenceList& list, std::uint64_t id) {
  for (const auto& c : list.clients()) {
    if (c.client_id() == id) return &c;
  }
  return nullptr;
}

struct Meeting {
  explicit Meeting(SessionHarness& harness) : h(harness), owner(*h.registry), guest(*h.registry) {
    owner.send(hello_message(1, "", "", 40, 30));
    EXPECT_TRUE(h.pump_until([&] { return owner.sink->count(Kind::kWelcome) == 1 && h.renderer.pending_count() == 1; }));
    h.render_and_deliver([&] { return owner.sink->frames().size() == 1; });
    session_id = welcome_of(*owner.sink).session_id();
    session = h.registry->find_by_id(session_id);
    guest.send(hello_message(1, session_id, session->tokens().viewer, 40, 30));
    EXPECT_TRUE(h.pump_until([&] { return guest.sink->frames().size() == 1; }));
    owner_id = welcome_of(*owner.sink).client_id();
    guest_id = welcome_of(*guest.sink).client_id();
    ack_all();
  }
  void ack_all() {
    for (TestClient* c : {&owner, &guest}) {
      const auto frames = c->sink->frames();
      if (!frames.empty()) c->send(ack_message(900, frames.back().seq()));
    }
    h.pump_for(std::chrono::milliseconds(3));
  }
  v1::ClientMessage control(std::uint64_t seq) {
    v1::ClientMessage m;
    m.set_seq(seq);
    return m;
  }
  SessionHarness& h;
  TestClient owner;
  TestClient guest;
  std::string session_id;
  std::shared_ptr<session::Session> session;
  std::uint64_t owner_id = 0;
  std::uint64_t guest_id = 0;
};

TEST(SessionControl, WelcomeCarriesTheClientIdAndEveryoneGetsThePresenceList) {
  SessionHarness h;
  Meeting m(h);
  EXPECT_NE(m.owner_id, 0u);
  EXPECT_NE(m.guest_id, 0u);
  EXPECT_NE(m.owner_id, m.guest_id);
  for (TestClient* c : {&m.owner, &m.guest}) {
    const auto list = last_presence(*c->sink);
    ASSERT_TRUE(list);
    ASSERT_EQ(list->clients_size(), 2);
    EXPECT_EQ(entry_for(*list, m.owner_id)->role(), v1::ROLE_OWNER);
    EXPECT_EQ(entry_for(*list, m.guest_id)->role(), v1::ROLE_VIEWER);
    EXPECT_EQ(entry_for(*list, m.guest_id)->name(), "test");
    EXPECT_FALSE(entry_for(*list, m.guest_id)->independent());
    EXPECT_EQ(list->presenter_id(), 0u);
  }
  // Leaving updates everyone else's list.
  m.guest.client->on_closed();
  ASSERT_TRUE(h.pump_until([&] { return last_presence(*m.owner.sink)->clients_size() == 1; }));
  EXPECT_EQ(last_presence(*m.owner.sink)->clients(0).client_id(), m.owner_id);
}

TEST(SessionControl, OwnerHandsOverControlAndRevokesIt) {
  SessionHarness h;
  Meeting m(h);
  // A viewer can neither move the camera nor hand control to itself.
  m.guest.send(camera_message(2, 0.4));
  auto self_grant = m.control(3);
  self_grant.mutable_grant_control()->set_client_id(m.guest_id);
  m.guest.send(self_grant);
  ASSERT_TRUE(h.pump_until([&] { return m.guest.sink->errors().size() == 2; }));
  EXPECT_EQ(m.guest.sink->errors()[0].code(), "permission_denied");
  EXPECT_EQ(m.guest.sink->errors()[1].code(), "permission_denied");
  EXPECT_EQ(m.guest.sink->errors()[1].request_seq(), 3u);

  auto grant = m.control(4);
  grant.mutable_grant_control()->set_client_id(m.guest_id);
  m.owner.send(grant);
  ASSERT_TRUE(h.pump_until([&] {
    const auto list = last_presence(*m.guest.sink);
    return list && entry_for(*list, m.guest_id)->role() == v1::ROLE_CONTROLLER;
  }));
  m.guest.send(camera_message(5, 0.4));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return m.owner.sink->frames().size() == 2; });
  EXPECT_EQ(m.owner.sink->frames().size(), 2u);  // the guest's turn reaches everyone
  m.ack_all();

  auto revoke = m.control(6);
  revoke.mutable_revoke_control()->set_client_id(m.guest_id);
  m.owner.send(revoke);
  ASSERT_TRUE(h.pump_until([&] { return entry_for(*last_presence(*m.guest.sink), m.guest_id)->role() == v1::ROLE_VIEWER; }));
  m.guest.send(camera_message(7, 0.9));
  ASSERT_TRUE(h.pump_until([&] { return m.guest.sink->errors().size() == 3; }));
  EXPECT_EQ(m.guest.sink->errors()[2].code(), "permission_denied");

  // Bad targets: unknown client, revoking the owner.
  auto unknown = m.control(8);
  unknown.mutable_grant_control()->set_client_id(987654321);
  m.owner.send(unknown);
  auto revoke_owner = m.control(9);
  revoke_owner.mutable_revoke_control()->set_client_id(m.owner_id);
  m.owner.send(revoke_owner);
  ASSERT_TRUE(h.pump_until([&] { return m.owner.sink->errors().size() == 2; }));
  EXPECT_EQ(m.owner.sink->errors()[0].code(), "not_found");
  EXPECT_EQ(m.owner.sink->errors()[1].code(), "invalid_argument");
}

TEST(SessionControl, OnlyThePresenterMovesTheSharedCameraAndTheOwnerTakesControlBack) {
  SessionHarness h;
  Meeting m(h);
  auto viewer_presenter = m.control(2);
  viewer_presenter.mutable_set_presenter()->set_client_id(m.guest_id);
  m.owner.send(viewer_presenter);
  ASSERT_TRUE(h.pump_until([&] { return m.owner.sink->errors().size() == 1; }));
  EXPECT_EQ(m.owner.sink->errors()[0].code(), "invalid_argument");  // a viewer cannot present

  auto grant = m.control(3);
  grant.mutable_grant_control()->set_client_id(m.guest_id);
  m.owner.send(grant);
  auto present = m.control(4);
  present.mutable_set_presenter()->set_client_id(m.guest_id);
  m.owner.send(present);
  ASSERT_TRUE(h.pump_until([&] { return last_presence(*m.owner.sink)->presenter_id() == m.guest_id; }));
  EXPECT_TRUE(entry_for(*last_presence(*m.owner.sink), m.guest_id)->presenter());
  // The owner is not the presenter: its camera is refused, the presenter's applies.
  const auto submitted = h.renderer.submitted();
  m.owner.send(camera_message(5, 0.3));
  ASSERT_TRUE(h.pump_until([&] { return m.owner.sink->errors().size() == 2; }));
  EXPECT_EQ(m.owner.sink->errors()[1].code(), "permission_denied");
  EXPECT_EQ(h.renderer.submitted(), submitted);
  m.guest.send(camera_message(6, 0.3));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return m.owner.sink->frames().size() == 2; });
  m.ack_all();

  // Take control back: the guest is a viewer again and the owner presents.
  m.owner.send([&] {
    auto take = m.control(7);
    take.mutable_take_control();
    return take;
  }());
  ASSERT_TRUE(h.pump_until([&] { return last_presence(*m.guest.sink)->presenter_id() == m.owner_id; }));
  EXPECT_EQ(entry_for(*last_presence(*m.guest.sink), m.guest_id)->role(), v1::ROLE_VIEWER);
  m.owner.send(camera_message(8, 0.6));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  // Only the owner may take control.
  auto guest_take = m.control(9);
  guest_take.mutable_take_control();
  const auto guest_errors = m.guest.sink->errors().size();
  m.guest.send(guest_take);
  ASSERT_TRUE(h.pump_until([&] { return m.guest.sink->errors().size() == guest_errors + 1; }));
  EXPECT_EQ(m.guest.sink->errors().back().code(), "permission_denied");
}

TEST(SessionControl, AnIndependentClientTurnsItsOwnCameraWithoutChangingTheOthers) {
  SessionHarness h;
  Meeting m(h);
  auto go = m.control(2);
  go.mutable_set_follow()->set_independent(true);
  m.guest.send(go);  // a viewer may look around on its own: it changes nothing shared
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  EXPECT_TRUE(entry_for(*last_presence(*m.owner.sink), m.guest_id)->independent());
  EXPECT_EQ(last_presence(*m.owner.sink)->independent_views(), 1u);
  const auto keys = h.renderer.pending_keys();
  ASSERT_EQ(keys.size(), 1u);
  EXPECT_TRUE((keys[0] & kIndependentKeyBit) != 0);  // its own render key
  h.render_and_deliver([&] { return m.guest.sink->frames().size() == 2; });
  m.ack_all();

  const auto owner_frames = m.owner.sink->frames().size();
  const auto shared_camera = m.session->stats().renders_submitted;
  m.guest.send(camera_message(3, 1.1));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  const auto own_job = h.renderer.peek_pending(keys[0]);
  ASSERT_TRUE(own_job);
  EXPECT_NEAR(own_job->scene.view.camera.orientation.y, std::sin(1.1 / 2), 1e-9);
  h.render_and_deliver([&] { return m.guest.sink->frames().size() == 3; });
  ASSERT_EQ(m.guest.sink->frames().size(), 3u);
  EXPECT_EQ(m.guest.sink->frames()[2].input_seq(), 3u);
  h.pump_for(std::chrono::milliseconds(10));
  EXPECT_EQ(m.owner.sink->frames().size(), owner_frames);  // the owner saw nothing of it
  EXPECT_EQ(m.session->stats().renders_submitted, shared_camera);
  m.ack_all();

  // The owner's camera moves the shared view only: the guest's view re-renders with its own
  // camera, the same picture, so nothing new reaches the guest.
  m.owner.send(camera_message(4, 0.2));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 2; }));
  EXPECT_NEAR(h.renderer.peek_pending(keys[0])->scene.view.camera.orientation.y, std::sin(1.1 / 2), 1e-9);
  h.render_and_deliver([&] { return m.owner.sink->frames().size() == owner_frames + 1; });
  h.pump_for(std::chrono::milliseconds(10));
  EXPECT_EQ(m.owner.sink->frames().size(), owner_frames + 1);
  EXPECT_EQ(m.guest.sink->frames().size(), 3u);
  m.ack_all();

  // A channel change reaches both views, the independent one keeping its own camera.
  v1::ClientMessage channel;
  channel.set_seq(5);
  channel.mutable_set_channel_params()->set_channel_index(0);
  auto* params = channel.mutable_set_channel_params()->mutable_params();
  params->set_visible(true);
  params->mutable_color()->set_r(0.2f);
  params->mutable_color()->set_g(0.9f);
  params->mutable_color()->set_b(0.3f);
  params->set_high_threshold(1.0f);
  params->set_gamma(1.0f);
  params->set_alpha_power(1.0f);
  params->set_luminance(1.0f);
  params->set_alpha(1.0f);
  params->set_boundary_max(0.5f);
  params->set_offset_high(1.0f);
  m.owner.send(channel);
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 2; })) << m.owner.sink->errors().size();
  const auto own_after = h.renderer.peek_pending(keys[0]);
  ASSERT_TRUE(own_after);
  EXPECT_NEAR(own_after->scene.view.camera.orientation.y, std::sin(1.1 / 2), 1e-9);
  EXPECT_FLOAT_EQ(own_after->scene.channels[0].color.g, 0.9f);
  h.render_and_deliver([&] { return m.guest.sink->frames().size() == 4 && m.owner.sink->frames().size() == owner_frames + 2; });
  ASSERT_EQ(m.guest.sink->frames().size(), 4u);
  EXPECT_EQ(m.guest.sink->frames()[3].input_seq(), 3u);  // still its own newest input
  EXPECT_NE(m.guest.sink->frames()[3].jpeg(), m.owner.sink->frames().back().jpeg());  // other camera
  m.ack_all();

  // Following again: the current shared frame at once, and shared frames from then on.
  auto back = m.control(6);
  back.mutable_set_follow()->set_independent(false);
  m.guest.send(back);
  ASSERT_TRUE(h.pump_until([&] { return m.guest.sink->frames().size() == 5; }));
  EXPECT_EQ(m.guest.sink->frames()[4].jpeg(), m.owner.sink->frames().back().jpeg());
  EXPECT_GT(m.guest.sink->frames()[4].seq(), m.guest.sink->frames()[3].seq());  // clients drop older seqs
  EXPECT_FALSE(entry_for(*last_presence(*m.owner.sink), m.guest_id)->independent());
}

TEST(SessionControl, IndependentViewsAreBoundedPerSession) {
  auto options = quiet_options();
  options.max_independent_views = 1;
  SessionHarness h(options);
  Meeting m(h);
  auto go = m.control(2);
  go.mutable_set_follow()->set_independent(true);
  m.guest.send(go);
  ASSERT_TRUE(h.pump_until([&] { return last_presence(*m.owner.sink)->independent_views() == 1; }));
  m.owner.send(go);
  ASSERT_TRUE(h.pump_until([&] { return m.owner.sink->errors().size() == 1; }));
  EXPECT_EQ(m.owner.sink->errors()[0].code(), "resource_exhausted");
  EXPECT_NE(m.owner.sink->errors()[0].message().find("independent views"), std::string::npos);
  EXPECT_FALSE(entry_for(*last_presence(*m.owner.sink), m.owner_id)->independent());
  // A leaving independent client frees its slot.
  m.guest.client->on_closed();
  ASSERT_TRUE(h.pump_until([&] { return last_presence(*m.owner.sink)->clients_size() == 1; }));
  m.owner.send(go);
  ASSERT_TRUE(h.pump_until([&] { return last_presence(*m.owner.sink)->independent_views() == 1; }));
}

TEST(SessionControl, ClientSettingsAreValidatedAndApplyToTheSendersView) {
  SessionHarness h;
  Meeting m(h);
  ASSERT_TRUE(last_settings(*m.owner.sink));
  EXPECT_EQ(last_settings(*m.owner.sink)->still_jpeg_quality(), 95u);
  auto settings = [&](std::uint64_t seq, auto fill) {
    auto msg = m.control(seq);
    fill(*msg.mutable_client_settings());
    return msg;
  };
  m.owner.send(settings(2, [](v1::ClientSettings& s) { s.set_frame_budget_ms(1.0); }));
  m.owner.send(settings(3, [](v1::ClientSettings& s) { s.set_frame_budget_ms(std::nan("")); }));
  m.owner.send(settings(4, [](v1::ClientSettings& s) { s.set_still_delay_ms(60000); }));
  m.owner.send(settings(5, [](v1::ClientSettings& s) { s.set_still_jpeg_quality(0); }));
  m.owner.send(settings(6, [](v1::ClientSettings& s) { s.set_still_jpeg_quality(101); }));
  ASSERT_TRUE(h.pump_until([&] { return m.owner.sink->errors().size() == 5; }));
  for (const auto& e : m.owner.sink->errors()) EXPECT_EQ(e.code(), "invalid_argument");
  // A viewer that follows cannot change the shared view's quality.
  m.guest.send(settings(7, [](v1::ClientSettings& s) { s.set_still_jpeg_quality(50); }));
  ASSERT_TRUE(h.pump_until([&] { return m.guest.sink->errors().size() == 1; }));
  EXPECT_EQ(m.guest.sink->errors()[0].code(), "permission_denied");

  // The owner sets the shared still quality: a re-render at that quality, and followers learn it.
  m.owner.send(settings(8, [](v1::ClientSettings& s) {
    s.set_still_jpeg_quality(60);
    s.set_frame_budget_ms(50);
  }));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return m.owner.sink->frames().size() == 2; });
  ASSERT_EQ(m.owner.sink->frames().size(), 2u);
  EXPECT_EQ(m.owner.sink->frames()[1].jpeg_quality(), 60u);
  ASSERT_TRUE(h.pump_until([&] { return last_settings(*m.guest.sink)->still_jpeg_quality() == 60u; }));
  EXPECT_DOUBLE_EQ(last_settings(*m.guest.sink)->frame_budget_ms(), 50.0);
  m.ack_all();

  // An independent viewer sets its own view's settings; the shared view keeps 60.
  auto go = m.control(9);
  go.mutable_set_follow()->set_independent(true);
  m.guest.send(go);
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return m.guest.sink->frames().size() == 3; });
  m.ack_all();
  m.guest.send(settings(10, [](v1::ClientSettings& s) { s.set_still_jpeg_quality(30); }));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return m.guest.sink->frames().size() == 4; });
  ASSERT_EQ(m.guest.sink->frames().size(), 4u);
  EXPECT_EQ(m.guest.sink->frames()[3].jpeg_quality(), 30u);
  EXPECT_EQ(last_settings(*m.guest.sink)->still_jpeg_quality(), 30u);
  EXPECT_EQ(last_settings(*m.owner.sink)->still_jpeg_quality(), 60u);
}

// Lossless stills on request (issue #5 p1): still_codec PNG makes the shared view's stills PNGs
// (Frame.codec says so); JPEG again brings JPEG back; an unknown codec is refused.
TEST(SessionControl, StillCodecPngSendsLosslessStills) {
  SessionHarness h;
  Meeting m(h);
  EXPECT_EQ(last_settings(*m.owner.sink)->still_codec(), v1::FRAME_CODEC_JPEG);
  auto codec = [&](std::uint64_t seq, int value) {
    auto msg = m.control(seq);
    msg.mutable_client_settings()->set_still_codec(static_cast<v1::FrameCodec>(value));
    return msg;
  };
  m.owner.send(codec(2, 7));
  ASSERT_TRUE(h.pump_until([&] { return m.owner.sink->errors().size() == 1; }));
  EXPECT_EQ(m.owner.sink->errors()[0].code(), "invalid_argument");

  m.owner.send(codec(3, v1::FRAME_CODEC_PNG));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return m.owner.sink->frames().size() == 2; });
  ASSERT_EQ(m.owner.sink->frames().size(), 2u);
  const v1::Frame png = m.owner.sink->frames()[1];  // a copy: later frames may grow the vector
  EXPECT_EQ(png.codec(), v1::FRAME_CODEC_PNG);
  EXPECT_EQ(png.tier(), v1::QUALITY_TIER_STILL);
  EXPECT_EQ(png.jpeg().rfind("\x89PNG\r\n\x1a\n", 0), 0u);
  ASSERT_TRUE(h.pump_until([&] { return last_settings(*m.guest.sink)->still_codec() == v1::FRAME_CODEC_PNG; }));
  m.ack_all();

  m.owner.send(codec(4, v1::FRAME_CODEC_JPEG));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return m.owner.sink->frames().size() == 3; });
  ASSERT_EQ(m.owner.sink->frames().size(), 3u);
  EXPECT_EQ(m.owner.sink->frames()[2].codec(), v1::FRAME_CODEC_JPEG);
  EXPECT_EQ(m.owner.sink->frames()[2].jpeg().rfind("\xff\xd8", 0), 0u);
}

TEST(SessionControl, AcksFeedTheInputToFrameHistogram) {
  SessionHarness h;
  Meeting m(h);
  const auto& metrics = h.registry->metrics();
  const auto renders = metrics.render_ms.count();
  EXPECT_GE(renders, 1u);  // the first frame
  EXPECT_GE(metrics.frame_bytes.count(), 1u);
  EXPECT_EQ(metrics.input_to_frame_ms.count(), 0u);  // Hello's viewport is no interaction
  m.owner.send(camera_message(2, 0.5));
  ASSERT_TRUE(h.pump_until([&] { return h.renderer.pending_count() == 1; }));
  h.render_and_deliver([&] { return m.owner.sink->frames().size() == 2; });
  EXPECT_EQ(metrics.input_to_frame_ms.count(), 0u);  // not acked yet
  m.ack_all();
  ASSERT_TRUE(h.pump_until([&] { return metrics.input_to_frame_ms.count() == 1; }));
  EXPECT_EQ(metrics.render_ms.count(), renders + 1);
  EXPECT_GT(metrics.input_to_frame_ms.sum(), 0.0);
  // The guest made no input: its ack of the same frame adds nothing.
  EXPECT_EQ(metrics.input_to_frame_ms.count(), 1u);
}

TEST(Histogram, CountsIntoCumulativeBucketsAndWritesPrometheusText) {
  constexpr std::array<double, 3> bounds{1.0, 10.0, 100.0};
  session::Histogram histogram(bounds);
  for (double v : {0.5, 1.0, 3.0, 50.0, 1000.0}) histogram.observe(v);
  histogram.observe(-1.0);                // ignored
  histogram.observe(std::nan(""));        // ignored
  EXPECT_EQ(histogram.count(), 5u);
  EXPECT_EQ(histogram.cumulative(0), 2u);  // 0.5 and 1.0 (le is inclusive)
  EXPECT_EQ(histogram.cumulative(1), 3u);
  EXPECT_EQ(histogram.cumulative(2), 4u);
  EXPECT_EQ(histogram.cumulative(3), 5u);
  EXPECT_NEAR(histogram.sum(), 1054.5, 1e-6);
  std::string text;
  histogram.write_prometheus(text, "x_ms", "Test.");
  EXPECT_EQ(text,
            "# HELP x_ms Test.\n# TYPE x_ms histogram\n"
            "x_ms_bucket{le=\"1\"} 2\nx_ms_bucket{le=\"10\"} 3\nx_ms_bucket{le=\"100\"} 4\n"
            "x_ms_bucket{le=\"+Inf\"} 5\nx_ms_sum 1054.5\nx_ms_count 5\n");
}

}  // namespace
}  // namespace fluocast::test
