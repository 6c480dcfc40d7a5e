// Session handling of the render messages of issue #4 (SPEC §3 channel groups).
#include <algorithm>

#include "render/default_scene.hpp"
#include "session/scene_codec.hpp"
#include "session/session.hpp"
#include "session/wire_format.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;

void Session::apply_groups(ClientState& client, std::uint64_t seq, const v1::SetGroups& set) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot change groups"), seq);
  }
  auto groups = groups_from_proto(set.groups(), static_cast<int>(scene_.channels.size()));
  if (!groups) return send_error(client, groups.error(), seq);
  if (*groups == scene_.groups) return;
  scene_.groups = std::move(*groups);
  note_change(&client, seq, true);
}

core::ViewParams* Session::view_by_id(std::uint32_t view_id) {
  if (view_id >= static_cast<std::uint32_t>(core::view_count(scene_.layout))) return nullptr;
  return &core::view_params(scene_, static_cast<int>(view_id));
}

void Session::set_view_camera(core::ViewParams& view, const core::Camera& camera) {
  view.camera = camera;
  if (!scene_.camera_sync) return;
  scene_.view.camera = camera;
  for (auto& v : scene_.extra_views) v.camera = camera;
}

void Session::apply_view_layout(ClientState& client, std::uint64_t seq, const v1::SetViewLayout& set) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot change the views"), seq);
  }
  core::ViewLayout layout = scene_.layout;
  if (set.layout() != v1::VIEW_LAYOUT_UNSPECIFIED) {
    if (set.layout() < v1::VIEW_LAYOUT_SINGLE || set.layout() > v1::VIEW_LAYOUT_QUAD) {
      return send_error(client, core::make_error(core::ErrorCode::kInvalidArgument, "view layout is unknown"), seq);
    }
    layout = static_cast<core::ViewLayout>(set.layout() - v1::VIEW_LAYOUT_SINGLE);
  }
  const bool camera_sync = set.has_camera_sync() ? set.camera_sync() : scene_.camera_sync;
  if (layout == scene_.layout && camera_sync == scene_.camera_sync) return;
  const auto wanted = static_cast<std::size_t>(core::view_count(layout) - 1);
  // New views: view 0's settings seen from the other standard directions (front, side, bottom).
  static constexpr core::StandardView kDirections[3] = {core::StandardView::kFront, core::StandardView::kRight,
                                                        core::StandardView::kBottom};
  const glm::dvec3 extent = render::dataset_extent_um(dataset_.dataset->info());
  while (scene_.extra_views.size() < wanted) {
    core::ViewParams v = scene_.view;
    const core::ViewTile tile = core::view_tile(layout, static_cast<int>(scene_.extra_views.size()) + 1, width_, height_);
    v.camera = core::standard_camera(kDirections[scene_.extra_views.size()], extent,
                                     static_cast<double>(std::max(tile.width, 1)) / std::max(tile.height, 1),
                                     scene_.view.camera.projection);
    scene_.extra_views.push_back(v);
  }
  scene_.extra_views.resize(wanted);
  scene_.layout = layout;
  scene_.camera_sync = camera_sync;
  if (scene_.camera_sync) {
    for (auto& v : scene_.extra_views) v.camera = scene_.view.camera;
  }
  note_change(&client, seq, true);
  // The new views (and their cameras) are made here, so the requester needs the scene too
  // (note_change tells only the others).
  v1::ServerMessage state;
  scene_to_proto(scene_, dataset_.name, state.mutable_scene_state()->mutable_scene());
  send_control(client, control_message(state));
}

}  // namespace fluocast::session
