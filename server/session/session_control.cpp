// Sessions for real use (issue #5): hand-over of control, the presenter, the presence list,
// following the shared view or looking around independently, and per-client quality settings.
// Member functions of Session, on its strand like the rest.
#include <algorithm>
#include <cmath>

#include "session/log.hpp"
#include "session/scene_codec.hpp"
#include "session/session.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;

namespace {

constexpr std::uint32_t kViewId = 0;
// Independent views' render keys: the top bit keeps them apart from the registry's session keys
// (small counters); client ids are unique in the process.
constexpr std::uint64_t kIndependentKeyBit = std::uint64_t{1} << 63;

core::Error denied(std::string message) {
  return core::make_error(core::ErrorCode::kPermissionDenied, std::move(message));
}
core::Error invalid_argument(std::string message) {
  return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message));
}

// The settings after applying `message` to `current`, or the first out-of-range field.
core::Result<stream::QualitySettings> merged_settings(stream::QualitySettings current,
                                                      const v1::ClientSettings& message) {
  if (message.has_frame_budget_ms()) {
    const double budget = message.frame_budget_ms();
    if (!std::isfinite(budget) || budget < 5.0 || budget > 1000.0) {
      return invalid_argument("frame budget must be between 5 and 1000 ms");
    }
    current.frame_budget_ms = budget;
  }
  if (message.has_still_delay_ms()) {
    if (message.still_delay_ms() > 10000) return invalid_argument("still delay must be between 0 and 10000 ms");
    current.still_delay = std::chrono::milliseconds(message.still_delay_ms());
  }
  if (message.has_adaptive()) current.tier_switching = message.adaptive();
  if (message.has_still_jpeg_quality()) {
    if (message.still_jpeg_quality() < 1 || message.still_jpeg_quality() > 100) {
      return invalid_argument("still JPEG quality must be between 1 and 100");
    }
    current.still.quality = static_cast<int>(message.still_jpeg_quality());
  }
  if (message.has_still_codec()) {
    if (message.still_codec() != v1::FRAME_CODEC_JPEG && message.still_codec() != v1::FRAME_CODEC_PNG) {
      return invalid_argument("still codec must be JPEG or PNG");
    }
    current.still.lossless = message.still_codec() == v1::FRAME_CODEC_PNG;
  }
  if (auto valid = stream::validate(current); !valid) return valid.error();
  return current;
}

}  // namespace

void Session::handle_session_control(ClientState& client, const v1::ClientMessage& message) {
  const std::uint64_t seq = message.seq();
  switch (message.msg_case()) {
    case v1::ClientMessage::kGrantControl: return grant_control(client, seq, message.grant_control().client_id());
    case v1::ClientMessage::kRevokeControl: return revoke_control(client, seq, message.revoke_control().client_id());
    case v1::ClientMessage::kTakeControl:
      if (client.role != Role::kOwner) return send_error(client, denied("only the owner can take control back"), seq);
      return take_control(client);
    case v1::ClientMessage::kSetPresenter: return set_presenter(client, seq, message.set_presenter().client_id());
    case v1::ClientMessage::kSetFollow: return set_follow(client, seq, message.set_follow().independent());
    case v1::ClientMessage::kClientSettings: return apply_client_settings(client, seq, message.client_settings());
    default: return;
  }
}

void Session::grant_control(ClientState& client, std::uint64_t seq, ClientId target_id) {
  if (client.role != Role::kOwner) return send_error(client, denied("only the owner can hand over control"), seq);
  ClientState* target = find_client(target_id);
  if (target == nullptr) return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such client"), seq);
  if (target->role != Role::kViewer) return;  // owners and controllers already steer
  target->role = Role::kController;
  log(LogLevel::kInfo, "session", "control granted", {{"session", id_}, {"client", std::to_string(target_id)}});
  after_role_change();
}

void Session::revoke_control(ClientState& client, std::uint64_t seq, ClientId target_id) {
  if (client.role != Role::kOwner) return send_error(client, denied("only the owner can revoke control"), seq);
  ClientState* target = find_client(target_id);
  if (target == nullptr) return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such client"), seq);
  if (target->role == Role::kOwner) return send_error(client, invalid_argument("the owner keeps control"), seq);
  if (target->role == Role::kViewer) return;
  target->role = Role::kViewer;
  if (presenter_ == target_id) presenter_ = 0;
  log(LogLevel::kInfo, "session", "control revoked", {{"session", id_}, {"client", std::to_string(target_id)}});
  after_role_change();
}

void Session::take_control(ClientState& client) {
  for (auto& other : clients_) {
    if (other.role != Role::kOwner) other.role = Role::kViewer;
  }
  presenter_ = client.id;
  log(LogLevel::kInfo, "session", "owner took control", {{"session", id_}, {"client", std::to_string(client.id)}});
  after_role_change();
}

void Session::set_presenter(ClientState& client, std::uint64_t seq, ClientId target_id) {
  if (client.role != Role::kOwner) return send_error(client, denied("only the owner can choose the presenter"), seq);
  if (target_id != 0) {
    const ClientState* target = find_client(target_id);
    if (target == nullptr) return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such client"), seq);
    if (!may_change_scene(target->role)) {
      return send_error(client, invalid_argument("the presenter must be the owner or a controller"), seq);
    }
  }
  if (presenter_ == target_id) return;
  presenter_ = target_id;
  broadcast_presence();
}

void Session::after_role_change() {
  const int old_width = width_;
  const int old_height = height_;
  update_render_size();  // viewers' window sizes count less than those of clients who steer
  if (width_ != old_width || height_ != old_height) {
    version_++;
    request_render();
  }
  broadcast_presence();
}

core::Status Session::may_move_shared_camera(const ClientState& client) const {
  if (presenter_ != 0 && presenter_ != client.id) {
    return denied("only the presenter moves the shared camera; look around independently instead");
  }
  return {};
}

bool Session::move_own_camera(ClientState& client, std::uint64_t seq, const v1::Camera& message) {
  if (!client.own_view) return false;
  if (message.view_id() != kViewId) {
    send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such view"), seq);
    return true;
  }
  auto camera = camera_from_proto(message, client.own_view->camera());
  if (!camera) {
    send_error(client, camera.error(), seq);
    return true;
  }
  client.own_view->set_camera(seq, *camera);
  return true;
}

std::size_t Session::independent_view_count() const {
  return static_cast<std::size_t>(
      std::count_if(clients_.begin(), clients_.end(), [](const ClientState& c) { return c.own_view != nullptr; }));
}

void Session::set_follow(ClientState& client, std::uint64_t seq, bool independent) {
  if (independent == (client.own_view != nullptr)) return;
  if (!independent) {
    close_own_view(client);
    // Back to the shared view: a fresh ack window and the current shared picture at once.
    client.in_flight_count = 0;
    client.pending.reset();
    client.pending_input_ns = 0;
    // Re-addressed with a new seq: the client drew its own view's newer seqs meanwhile, and
    // clients drop frames older than the newest they drew.
    if (last_frame_) {
      FrameMeta meta = last_frame_->meta;
      meta.seq = ++frame_seq_;
      send_frame(client, make_frame_parts(meta, last_frame_->jpeg), client.reflected_seq);
    }
    send_quality(client);
    update_render_size();
    broadcast_presence();
    return;
  }
  if (independent_view_count() >= options_.max_independent_views) {
    return send_error(client,
                      core::make_error(core::ErrorCode::kResourceExhausted,
                                       "this session already has " + std::to_string(options_.max_independent_views) +
                                           " independent views (the limit); follow the shared view instead"),
                      seq);
  }
  IndependentView::Config config;
  config.render_key = kIndependentKeyBit | client.id;
  config.view_id = kViewId;
  config.max_unacked_frames = options_.max_unacked_frames;
  config.max_render_size = options_.max_render_size;
  config.quality = quality_;  // starts from the shared view's settings
  IndependentView::Engines engines{services_.renderer, services_.encoders, services_.metrics};
  auto scene_source = [weak = weak_from_this()](render::RenderJob& job) {
    auto self = weak.lock();
    if (!self || self->closed_ || !self->dataset_.timepoint) return false;
    job.timepoint = self->dataset_.timepoint;
    job.scene = self->scene_;
    job.overlay_key = self->render_key_;  // the session's selection tints and label overlays
    return true;
  };
  auto next_seq = [weak = weak_from_this()]() -> std::uint64_t {
    auto self = weak.lock();
    return self && !self->closed_ ? ++self->frame_seq_ : 0;
  };
  const std::pair<int, int> size = client.viewport.value_or(std::pair<int, int>(width_, height_));
  client.pending.reset();
  client.in_flight_count = 0;
  client.own_view = IndependentView::create(strand_, std::move(engines), config, std::move(scene_source),
                                            std::move(next_seq), client.sink, scene_.view.camera, size);
  client.own_view->start();
  update_render_size();
  broadcast_presence();
}

void Session::close_own_view(ClientState& client) {
  if (!client.own_view) return;
  client.own_view->close();
  client.own_view.reset();
}

void Session::notify_independent_views(const ClientState* source, std::uint64_t seq, bool is_input) {
  for (auto& client : clients_) {
    if (client.own_view) client.own_view->scene_changed(&client == source ? seq : 0, is_input && &client == source);
  }
}

void Session::apply_client_settings(ClientState& client, std::uint64_t seq, const v1::ClientSettings& message) {
  if (client.own_view) {
    auto settings = merged_settings(client.own_view->quality(), message);
    if (!settings) return send_error(client, settings.error(), seq);
    client.own_view->set_quality(*settings);
    return send_quality(client);
  }
  if (!may_change_scene(client.role)) {
    return send_error(client, denied("viewers cannot change the shared view's quality; look around independently"), seq);
  }
  auto settings = merged_settings(quality_, message);
  if (!settings) return send_error(client, settings.error(), seq);
  quality_ = *settings;
  if (!quality_.tier_switching && tier_ == stream::QualityTier::kInteractive) {
    still_timer_.cancel();
    tier_ = stream::QualityTier::kStill;
  }
  // Render once with the new settings so a new still quality shows at once.
  version_++;
  dedup_.reset();
  request_render();
  for (auto& other : clients_) {
    if (!other.own_view) send_quality(other);
  }
}

void Session::send_quality(ClientState& client) {
  const stream::QualitySettings& quality = client.own_view ? client.own_view->quality() : quality_;
  v1::ServerMessage message;
  auto* settings = message.mutable_client_settings();
  settings->set_frame_budget_ms(quality.frame_budget_ms);
  settings->set_still_delay_ms(static_cast<std::uint32_t>(quality.still_delay.count()));
  settings->set_adaptive(quality.tier_switching);
  settings->set_still_jpeg_quality(static_cast<std::uint32_t>(quality.still.quality));
  settings->set_still_codec(quality.still.lossless ? v1::FRAME_CODEC_PNG : v1::FRAME_CODEC_JPEG);
  send_control(client, control_message(message));
}

void Session::broadcast_presence() {
  if (closed_ || clients_.empty()) return;
  v1::ServerMessage message;
  auto* list = message.mutable_presence();
  for (const auto& client : clients_) {
    auto* entry = list->add_clients();
    entry->set_client_id(client.id);
    entry->set_name(client.name);
    entry->set_role(role_to_proto(client.role));
    entry->set_presenter(client.id == presenter_);
    entry->set_independent(client.own_view != nullptr);
  }
  list->set_presenter_id(presenter_);
  list->set_independent_views(static_cast<std::uint32_t>(independent_view_count()));
  list->set_max_independent_views(static_cast<std::uint32_t>(options_.max_independent_views));
  const OutboundMessage presence = control_message(message);
  for (auto& client : clients_) send_control(client, presence);
}

}  // namespace fluocast::session
