// Session handling of the issue #4 render messages: channel groups (SetGroups), parameter sync
// within a group, overlays and equalization in ViewParams; bad input -> Error, scene unchanged.
#include <gtest/gtest.h>

#include <limits>

#include "session/scene_codec.hpp"
#include "session_test_support.hpp"

namespace fluocast::test {
namespace {

using Kind = v1::ServerMessage::MsgCase;

v1::Welcome join(SessionHarness& h, TestClient& c) {
  c.send(hello_message(1, "", "", 40, 30));
  EXPECT_TRUE(h.pump_until([&] { return c.sink->count(Kind::kWelcome) == 1; }));
  for (const auto& m : c.sink->messages()) {
    if (m.has_welcome()) return m.welcome();
  }
  return {};
}

v1::Scene scene_seen_by_a_late_joiner(SessionHarness& h, const v1::Welcome& welcome) {
  TestClient late(*h.registry);
  late.send(hello_message(1, welcome.session_id(), welcome.token()));
  EXPECT_TRUE(h.pump_until([&] { return late.sink->count(Kind::kWelcome) == 1; }));
  return late.sink->messages()[0].welcome().scene();
}

TEST(RenderMessages, GroupsAreSetValidatedAndSyncTheirMembers) {
  SessionHarness h;
  TestClient c(*h.registry);
  const auto welcome = join(h, c);
  ASSERT_GE(welcome.scene().channels_size(), 3);

  v1::ClientMessage set;
  set.set_seq(2);
  auto* g = set.mutable_set_groups()->add_groups();
  g->set_name("membrane");
  g->add_channels(0);
  g->add_channels(2);
  g->set_mix(v1::CHANNEL_MIX_COMPOSITE);
  g->mutable_tone()->set_gamma(1.5f);
  g->mutable_tone()->set_luminance(1.0f);
  g->set_sync(core::kSyncThreshold | core::kSyncGamma);
  c.send(set);

  // Channel 0's new threshold and gamma reach channel 2 (same group), not channel 1.
  v1::ClientMessage change;
  change.set_seq(3);
  change.mutable_set_channel_params()->set_channel_index(0);
  *change.mutable_set_channel_params()->mutable_params() = welcome.scene().channels(0);
  change.mutable_set_channel_params()->mutable_params()->set_low_threshold(0.25f);
  change.mutable_set_channel_params()->mutable_params()->set_gamma(2.0f);
  change.mutable_set_channel_params()->mutable_params()->set_luminance(0.5f);
  c.send(change);
  h.pump_for(std::chrono::milliseconds(20));
  EXPECT_TRUE(c.sink->errors().empty());

  const auto scene = scene_seen_by_a_late_joiner(h, welcome);
  ASSERT_EQ(scene.groups_size(), 1);
  EXPECT_EQ(scene.groups(0).name(), "membrane");
  EXPECT_EQ(scene.groups(0).mix(), v1::CHANNEL_MIX_COMPOSITE);
  EXPECT_FLOAT_EQ(scene.groups(0).tone().gamma(), 1.5f);
  EXPECT_FLOAT_EQ(scene.channels(2).low_threshold(), 0.25f);
  EXPECT_FLOAT_EQ(scene.channels(2).gamma(), 2.0f);
  EXPECT_FLOAT_EQ(scene.channels(2).luminance(), welcome.scene().channels(2).luminance()) << "not synced";
  EXPECT_FLOAT_EQ(scene.channels(1).low_threshold(), welcome.scene().channels(1).low_threshold());
  EXPECT_FLOAT_EQ(scene.channels(0).luminance(), 0.5f);
}

TEST(RenderMessages, BadGroupsGetAnErrorAndLeaveTheGroupsUnchanged) {
  SessionHarness h;
  TestClient c(*h.registry);
  const auto welcome = join(h, c);
  auto group_message = [](std::uint64_t seq, std::vector<std::uint32_t> channels, int mix = 1) {
    v1::ClientMessage m;
    m.set_seq(seq);
    auto* g = m.mutable_set_groups()->add_groups();
    for (auto ch : channels) g->add_channels(ch);
    g->set_mix(static_cast<v1::ChannelMix>(mix));
    return m;
  };
  c.send(group_message(2, {0, 99}));
  c.send(group_message(3, {0xFFFFFFFFu}));
  c.send(group_message(4, {0}, 42));
  v1::ClientMessage twice;
  twice.set_seq(5);
  twice.mutable_set_groups()->add_groups()->add_channels(1);
  twice.mutable_set_groups()->add_groups()->add_channels(1);
  c.send(twice);
  v1::ClientMessage bad_tone = group_message(6, {0});
  bad_tone.mutable_set_groups()->mutable_groups(0)->mutable_tone()->set_gamma(std::numeric_limits<float>::quiet_NaN());
  c.send(bad_tone);
  ASSERT_TRUE(h.pump_until([&] { return c.sink->errors().size() == 5; }));
  for (const auto& e : c.sink->errors()) EXPECT_EQ(e.code(), "invalid_argument") << e.message();
  EXPECT_EQ(scene_seen_by_a_late_joiner(h, welcome).groups_size(), 0);
}

TEST(RenderMessages, OverlaysAndEqualizationTravelInViewParams) {
  core::ViewParams view;
  view.tone.equalization = 0.4f;
  view.shading_overlay = 0.3f;
  view.shadow_overlay = 0.6f;
  view.shadow_direction_deg = -45.0f;
  v1::ViewParams m;
  session::view_params_to_proto(view, 0, &m);
  auto back = session::view_params_from_proto(m, core::ViewParams{});
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->tone.equalization, 0.4f);
  EXPECT_EQ(back->shading_overlay, 0.3f);
  EXPECT_EQ(back->shadow_overlay, 0.6f);
  EXPECT_EQ(back->shadow_direction_deg, -45.0f);
  // Absent overlays keep the current ones; out of range is an error.
  m.clear_overlays();
  auto kept = session::view_params_from_proto(m, view);
  ASSERT_TRUE(kept.ok());
  EXPECT_EQ(kept->shadow_overlay, 0.6f);
  m.mutable_overlays()->set_shadow(1.5f);
  EXPECT_FALSE(session::view_params_from_proto(m, view).ok());
  m.mutable_overlays()->set_shadow(0.0f);
  m.mutable_tone()->set_equalization(std::numeric_limits<float>::infinity());
  EXPECT_FALSE(session::view_params_from_proto(m, view).ok());
}

TEST(RenderMessages, SavedScenesKeepTheirGroups) {
  core::Scene scene;
  scene.channels.resize(3);
  scene.groups.push_back({.name = "g", .channels = {2, 1}, .mix = core::ChannelMix::kLayered,
                          .tone = {.gamma = 2.0f, .luminance = 1.2f, .equalization = 0.5f}, .sync = core::kSyncAll});
  v1::Scene m;
  session::scene_to_proto(scene, "demo", &m);
  auto back = session::scene_from_proto(m, 3);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->groups, scene.groups);
  EXPECT_FALSE(session::scene_from_proto(m, 2).ok()) << "channel count mismatch";
}

TEST(RenderMessages, ViewLayoutsAddressViewsByIdAndSyncCameras) {
  SessionHarness h;
  TestClient c(*h.registry);
  const auto welcome = join(h, c);
  v1::ClientMessage layout;
  layout.set_seq(2);
  layout.mutable_set_view_layout()->set_layout(v1::VIEW_LAYOUT_QUAD);
  c.send(layout);
  h.pump_for(std::chrono::milliseconds(20));
  // The requester gets the scene with the new views too (it cannot know their cameras).
  ASSERT_TRUE(h.pump_until([&] { return c.sink->count(Kind::kSceneState) >= 1; }));
  auto scene = scene_seen_by_a_late_joiner(h, welcome);
  ASSERT_EQ(scene.layout(), v1::VIEW_LAYOUT_QUAD);
  ASSERT_EQ(scene.extra_views_size(), 3);
  EXPECT_EQ(scene.extra_views(1).view_id(), 2u);
  // A camera for view 2 moves only view 2.
  v1::ClientMessage cam;
  cam.set_seq(3);
  *cam.mutable_camera() = scene.extra_views(1).camera();
  cam.mutable_camera()->set_distance(scene.extra_views(1).camera().distance() * 2.0);
  c.send(cam);
  h.pump_for(std::chrono::milliseconds(20));
  auto moved = scene_seen_by_a_late_joiner(h, welcome);
  EXPECT_DOUBLE_EQ(moved.extra_views(1).camera().distance(), scene.extra_views(1).camera().distance() * 2.0);
  EXPECT_DOUBLE_EQ(moved.view().camera().distance(), scene.view().camera().distance());
  // With camera sync every view follows.
  v1::ClientMessage sync;
  sync.set_seq(4);
  sync.mutable_set_view_layout()->set_camera_sync(true);
  c.send(sync);
  v1::ClientMessage cam0;
  cam0.set_seq(5);
  *cam0.mutable_camera() = scene.view().camera();
  cam0.mutable_camera()->set_distance(scene.view().camera().distance() * 3.0);
  c.send(cam0);
  h.pump_for(std::chrono::milliseconds(20));
  auto synced = scene_seen_by_a_late_joiner(h, welcome);
  EXPECT_TRUE(synced.camera_sync());
  for (const auto& v : synced.extra_views()) EXPECT_DOUBLE_EQ(v.camera().distance(), scene.view().camera().distance() * 3.0);
  EXPECT_TRUE(c.sink->errors().empty());
  // View 4 does not exist in a quad; an unknown layout is an error.
  v1::ClientMessage far = cam0;
  far.set_seq(6);
  far.mutable_camera()->set_view_id(4);
  c.send(far);
  v1::ClientMessage unknown;
  unknown.set_seq(7);
  unknown.mutable_set_view_layout()->set_layout(static_cast<v1::ViewLayout>(9));
  c.send(unknown);
  // SetViewParams addresses one view: view 3 turns MIP, the others keep their mode; view 7 and a
  // NaN step in view 1 are errors.
  v1::ClientMessage mip;
  mip.set_seq(8);
  *mip.mutable_set_view_params()->mutable_params() = synced.extra_views(2);
  mip.mutable_set_view_params()->mutable_params()->set_mode(v1::RENDER_MODE_MIP);
  c.send(mip);
  v1::ClientMessage nowhere = mip;
  nowhere.set_seq(9);
  nowhere.mutable_set_view_params()->mutable_params()->set_view_id(7);
  c.send(nowhere);
  v1::ClientMessage nan = mip;
  nan.set_seq(10);
  *nan.mutable_set_view_params()->mutable_params() = synced.extra_views(0);
  nan.mutable_set_view_params()->mutable_params()->set_sample_distance_voxels(std::numeric_limits<float>::quiet_NaN());
  c.send(nan);
  ASSERT_TRUE(h.pump_until([&] { return c.sink->errors().size() == 4; }));
  EXPECT_EQ(c.sink->errors()[0].code(), "not_found");
  EXPECT_EQ(c.sink->errors()[1].code(), "invalid_argument");
  EXPECT_EQ(c.sink->errors()[2].code(), "not_found");
  EXPECT_EQ(c.sink->errors()[3].code(), "invalid_argument");
  const auto after = scene_seen_by_a_late_joiner(h, welcome);
  EXPECT_EQ(after.extra_views(2).mode(), v1::RENDER_MODE_MIP);
  EXPECT_EQ(after.extra_views(2).view_id(), 3u);
  EXPECT_EQ(after.view().mode(), synced.view().mode());
  EXPECT_EQ(after.extra_views(0).sample_distance_voxels(), synced.extra_views(0).sample_distance_voxels());
  EXPECT_EQ(after.layout(), v1::VIEW_LAYOUT_QUAD);
  // Back to one view: the extra views go, view 0 stays.
  v1::ClientMessage one;
  one.set_seq(11);
  one.mutable_set_view_layout()->set_layout(v1::VIEW_LAYOUT_SINGLE);
  c.send(one);
  h.pump_for(std::chrono::milliseconds(20));
  const auto single = scene_seen_by_a_late_joiner(h, welcome);
  EXPECT_EQ(single.layout(), v1::VIEW_LAYOUT_SINGLE);
  EXPECT_EQ(single.extra_views_size(), 0);
  EXPECT_TRUE(single.camera_sync()) << "sync is kept when the message leaves it out";
}

}  // namespace
}  // namespace fluocast::test
