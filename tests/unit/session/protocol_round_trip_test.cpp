// The wire protocol (protocol/fluocast/v1/fluocast.proto): every envelope survives serialization,
// the zero-copy split Frame encoding parses exactly like a protobuf-built Frame, and the scene
// codec round-trips core structs.
#include <cmath>
#include <string>

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include "fluocast/v1/fluocast.pb.h"
#include "session/scene_codec.hpp"
#include "session/wire_format.hpp"
#include "session_test_support.hpp"

namespace fluocast::test {
namespace {

using google::protobuf::util::MessageDifferencer;

template <typename Message>
Message round_trip(const Message& m) {
  std::string bytes;
  EXPECT_TRUE(m.SerializeToString(&bytes));
  Message parsed;
  EXPECT_TRUE(parsed.ParseFromString(bytes));
  return parsed;
}

TEST(Protocol, EveryClientMessageRoundTrips) {
  std::vector<v1::ClientMessage> messages;
  messages.push_back(hello_message(1, "abc", "def", 640, 480));
  messages.push_back(camera_message(2, 0.25, 1.5));
  messages.push_back(ack_message(3, 77));
  v1::ClientMessage viewport;
  viewport.set_seq(4);
  viewport.mutable_viewport()->set_width(1920);
  viewport.mutable_viewport()->set_height(1080);
  messages.push_back(viewport);
  v1::ClientMessage channel;
  channel.set_seq(5);
  channel.mutable_set_channel_params()->set_channel_index(2);
  session::channel_params_to_proto(core::ChannelParams{}, channel.mutable_set_channel_params()->mutable_params());
  messages.push_back(channel);
  v1::ClientMessage view;
  view.set_seq(6);
  session::view_params_to_proto(core::ViewParams{}, 0, view.mutable_set_view_params()->mutable_params());
  messages.push_back(view);
  v1::ClientMessage ping;
  ping.set_seq(7);
  ping.mutable_ping()->set_client_time_ms(123456789);
  messages.push_back(ping);
  for (const auto& m : messages) {
    EXPECT_TRUE(MessageDifferencer::Equals(m, round_trip(m))) << m.DebugString();
  }
  EXPECT_EQ(round_trip(messages[0]).hello().viewport().width(), 640u);
  EXPECT_EQ(round_trip(messages[2]).frame_ack().seq(), 77u);
}

TEST(Protocol, EveryServerMessageRoundTrips) {
  v1::ServerMessage welcome;
  welcome.mutable_welcome()->set_session_id("s");
  welcome.mutable_welcome()->set_role(v1::ROLE_CONTROLLER);
  welcome.mutable_welcome()->mutable_dataset()->set_channel_count(3);
  v1::ServerMessage error;
  error.mutable_error()->set_code("invalid_argument");
  error.mutable_error()->set_request_seq(9);
  v1::ServerMessage pong;
  pong.mutable_pong()->set_client_time_ms(5);
  v1::ServerMessage state;
  state.mutable_scene_state()->mutable_scene()->set_revision(12);
  for (const auto& m : {welcome, error, pong, state}) {
    EXPECT_TRUE(MessageDifferencer::Equals(m, round_trip(m))) << m.DebugString();
  }
}

TEST(Protocol, SplitFrameEncodingParsesAsAProtobufFrame) {
  for (const std::size_t jpeg_size : {std::size_t{0}, std::size_t{5}, std::size_t{200}, std::size_t{70000}}) {
    for (const std::uint64_t input_seq : {std::uint64_t{0}, std::uint64_t{1}, std::uint64_t{300},
                                          std::uint64_t{1} << 63}) {
      std::string jpeg(jpeg_size, '\0');
      for (std::size_t i = 0; i < jpeg.size(); ++i) jpeg[i] = static_cast<char>(i * 31 + 7);
      session::FrameMeta meta;
      meta.view_id = 3;
      meta.seq = 1234567;
      meta.scene_revision = 99;
      meta.tier = v1::QUALITY_TIER_INTERACTIVE;
      meta.width = 640;
      meta.height = 360;
      meta.render_ms = 12.5f;
      meta.encode_ms = 3.25f;
      meta.jpeg_quality = 70;
      const auto parts = session::make_frame_parts(meta, std::make_shared<const std::string>(jpeg));
      const auto message = session::frame_message(parts, input_seq);
      EXPECT_EQ(message.kind, session::OutboundMessage::Kind::kFrame);
      EXPECT_EQ(message.frame_seq, meta.seq);

      v1::ServerMessage parsed;
      ASSERT_TRUE(parsed.ParseFromString(flatten(message)));
      ASSERT_TRUE(parsed.has_frame());
      v1::ServerMessage expected;
      auto* f = expected.mutable_frame();
      f->set_view_id(3);
      f->set_seq(1234567);
      f->set_jpeg(jpeg);
      f->set_scene_revision(99);
      f->set_tier(v1::QUALITY_TIER_INTERACTIVE);
      f->set_width(640);
      f->set_height(360);
      f->set_render_ms(12.5f);
      f->set_encode_ms(3.25f);
      f->set_input_seq(input_seq);
      f->set_jpeg_quality(70);
      EXPECT_TRUE(MessageDifferencer::Equals(parsed, expected)) << "jpeg " << jpeg_size << " seq " << input_seq;
      // The shared parts are the same objects for every client: no copy per recipient.
      const auto other = session::frame_message(parts, input_seq + 1);
      EXPECT_EQ(other.parts[1].get(), parts.jpeg.get());
      EXPECT_EQ(other.parts[0].get(), parts.fields.get());
    }
  }
}

TEST(Protocol, ErrorMessagesCarryStableCodes) {
  const auto message = session::error_message(core::make_error(core::ErrorCode::kPermissionDenied, "no"), 42);
  v1::ServerMessage parsed;
  ASSERT_TRUE(parsed.ParseFromString(flatten(message)));
  EXPECT_EQ(parsed.error().code(), "permission_denied");
  EXPECT_EQ(parsed.error().message(), "no");
  EXPECT_EQ(parsed.error().request_seq(), 42u);
}

TEST(SceneCodec, SceneRoundTripsThroughTheProtocol) {
  core::Scene scene;
  scene.revision = 17;
  scene.timepoint = 2;
  core::ChannelParams a;
  a.color = {0.1f, 0.2f, 0.3f};
  a.gamma = 2.0f;
  a.shading = true;
  core::ChannelParams b;
  b.visible = false;
  b.low_threshold = 0.2f;
  b.high_threshold = 0.8f;
  scene.channels = {a, b};
  scene.view.mode = core::RenderMode::kMip;
  scene.view.sample_distance_voxels = 1.5f;
  scene.view.camera.projection = core::Projection::kPerspective;
  scene.view.camera.distance = 321.0;
  scene.view.camera.orientation = glm::normalize(glm::dquat(0.9, 0.1, 0.3, 0.2));
  v1::Scene message;
  session::scene_to_proto(scene, "demo", &message);
  EXPECT_EQ(message.dataset(), "demo");
  auto back = session::scene_from_proto(round_trip(message), 2);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->revision, 17u);
  EXPECT_EQ(back->timepoint, 2);
  ASSERT_EQ(back->channels.size(), 2u);
  EXPECT_EQ(back->channels[0].color, a.color);
  EXPECT_EQ(back->channels[0].gamma, 2.0f);
  EXPECT_TRUE(back->channels[0].shading);
  EXPECT_FALSE(back->channels[1].visible);
  EXPECT_EQ(back->channels[1].high_threshold, 0.8f);
  EXPECT_EQ(back->view.mode, core::RenderMode::kMip);
  EXPECT_EQ(back->view.sample_distance_voxels, 1.5f);
  EXPECT_EQ(back->view.camera.projection, core::Projection::kPerspective);
  EXPECT_EQ(back->view.camera.distance, 321.0);
  EXPECT_NEAR(back->view.camera.orientation.x, scene.view.camera.orientation.x, 1e-12);
  // A saved scene for another dataset is refused, not half-applied.
  EXPECT_FALSE(session::scene_from_proto(message, 3).ok());
}

TEST(SceneCodec, MixColormapToneAndClippingTravelAndAbsentFieldsKeepTheCurrentValues) {
  core::ViewParams view;
  view.mode = core::RenderMode::kMip;
  view.channel_mix = core::ChannelMix::kLayered;
  view.colormap = core::Colormap::kHot;
  view.tone = {2.2f, 1.5f};
  view.clip.low = {0.1f, 0.2f, 0.0f};
  view.clip.high = {0.9f, 0.8f, 0.5f};
  view.clip.rotation = glm::normalize(glm::dquat(0.8, 0.2, 0.1, 0.3));
  v1::ViewParams message;
  session::view_params_to_proto(view, 0, &message);
  auto back = session::view_params_from_proto(round_trip(message), core::ViewParams{});
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->channel_mix, core::ChannelMix::kLayered);
  EXPECT_EQ(back->colormap, core::Colormap::kHot);
  EXPECT_EQ(back->tone.gamma, 2.2f);
  EXPECT_EQ(back->tone.luminance, 1.5f);
  EXPECT_EQ(back->clip.low, view.clip.low);
  EXPECT_EQ(back->clip.high, view.clip.high);
  EXPECT_NEAR(back->clip.rotation.z, view.clip.rotation.z, 1e-12);

  // A client that knows none of these fields (older web client) leaves them as they are.
  v1::ViewParams plain = message;
  plain.clear_channel_mix();
  plain.clear_colormap();
  plain.clear_tone();
  plain.clear_clip();
  auto kept = session::view_params_from_proto(plain, view);
  ASSERT_TRUE(kept.ok()) << kept.error().message;
  EXPECT_EQ(kept->channel_mix, core::ChannelMix::kLayered);
  EXPECT_EQ(kept->colormap, core::Colormap::kHot);
  EXPECT_EQ(kept->tone.gamma, 2.2f);
  EXPECT_EQ(kept->clip.high, view.clip.high);

  // Out-of-range values are refused, naming the problem.
  v1::ViewParams bad = message;
  bad.mutable_tone()->set_gamma(std::nanf(""));
  EXPECT_FALSE(session::view_params_from_proto(bad, view).ok());
  bad = message;
  bad.mutable_clip()->mutable_low()->set_x(0.95);  // low above high
  EXPECT_FALSE(session::view_params_from_proto(bad, view).ok());
  bad = message;
  bad.set_colormap(static_cast<v1::Colormap>(42));
  EXPECT_FALSE(session::view_params_from_proto(bad, view).ok());
  bad = message;
  bad.set_channel_mix(static_cast<v1::ChannelMix>(9));
  EXPECT_FALSE(session::view_params_from_proto(bad, view).ok());

  // Per-channel tone travels with the channel.
  core::ChannelParams channel;
  channel.tone = {0.5f, 0.7f};
  v1::ChannelParams channel_message;
  session::channel_params_to_proto(channel, &channel_message);
  auto channel_back = session::channel_params_from_proto(round_trip(channel_message));
  ASSERT_TRUE(channel_back.ok()) << channel_back.error().message;
  EXPECT_EQ(channel_back->tone.gamma, 0.5f);
  EXPECT_EQ(channel_back->tone.luminance, 0.7f);
}

TEST(SceneCodec, UnspecifiedProjectionKeepsTheCurrentOneAndBadValuesFail) {
  core::Camera current;
  current.projection = core::Projection::kPerspective;
  auto message = camera_message(1, 0.3).camera();
  message.set_projection(v1::PROJECTION_UNSPECIFIED);
  auto camera = session::camera_from_proto(message, current);
  ASSERT_TRUE(camera.ok());
  EXPECT_EQ(camera->projection, core::Projection::kPerspective);
  message.set_fov_y_deg(500.0);
  EXPECT_FALSE(session::camera_from_proto(message, current).ok());
  auto zero = camera_message(1, 0.3).camera();
  zero.clear_orientation();  // all-zero quaternion
  EXPECT_FALSE(session::camera_from_proto(zero, current).ok());
}

}  // namespace
}  // namespace fluocast::test
