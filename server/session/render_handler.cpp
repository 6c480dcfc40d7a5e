// Session handling of the render messages of issue #4 (SPEC §3 channel groups).
#include "session/scene_codec.hpp"
#include "session/session.hpp"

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

}  // namespace fluocast::session
