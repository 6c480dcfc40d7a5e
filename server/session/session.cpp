#include "session/session.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <boost/asio/post.hpp>

#include "render/default_scene.hpp"
#include "session/frame_stages.hpp"
#include "session/log.hpp"
#include "session/scene_codec.hpp"
#include "session/strand_callbacks.hpp"
#include "session/tokens.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;
namespace asio = boost::asio;

namespace {

constexpr std::uint32_t kViewId = 0;  // one view per session for now
constexpr auto kEncodeRetryDelay = std::chrono::milliseconds(5);
constexpr auto kRenderRetryDelay = std::chrono::milliseconds(10);

core::Error invalid(std::string message) {
  return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message));
}

core::Scene initial_scene(const SessionDataset& dataset, int width, int height) {
  core::Scene scene = render::make_default_scene(dataset.dataset->info(), static_cast<double>(width) / height);
  if (dataset.timepoint) render::apply_noise_floor_thresholds(scene, *dataset.timepoint);  // no fog from the noise floor
  scene.revision = 1;
  return scene;
}

bool same_camera(const core::Camera& a, const core::Camera& b) {
  return a.target == b.target && a.orientation == b.orientation && a.distance == b.distance &&
         a.fov_y_deg == b.fov_y_deg && a.ortho_height_um == b.ortho_height_um && a.projection == b.projection;
}

bool same_channel(const core::ChannelParams& a, const core::ChannelParams& b) {
  return a.visible == b.visible && a.color == b.color && a.invert == b.invert && a.low_threshold == b.low_threshold &&
         a.high_threshold == b.high_threshold && a.soft_threshold == b.soft_threshold &&
         a.boundary_low == b.boundary_low && a.boundary_high == b.boundary_high && a.boundary_max == b.boundary_max &&
         a.offset_low == b.offset_low && a.offset_high == b.offset_high && a.gamma == b.gamma &&
         a.alpha_power == b.alpha_power && a.luminance == b.luminance && a.alpha == b.alpha &&
         a.shading == b.shading && a.shading_strength == b.shading_strength && a.shininess == b.shininess &&
         a.tone == b.tone;
}

bool same_view(const core::ViewParams& a, const core::ViewParams& b) {
  return a.mode == b.mode && a.sample_distance_voxels == b.sample_distance_voxels && a.background == b.background &&
         a.depth_cue == b.depth_cue && same_camera(a.camera, b.camera) && a.channel_mix == b.channel_mix &&
         a.colormap == b.colormap && a.tone == b.tone && a.shading_overlay == b.shading_overlay &&
         a.shadow_overlay == b.shadow_overlay && a.shadow_direction_deg == b.shadow_direction_deg &&
         a.clip.low == b.clip.low && a.clip.high == b.clip.high && a.clip.rotation == b.clip.rotation;
}

}  // namespace

const char* role_name(Role role) {
  switch (role) {
    case Role::kOwner: return "owner";
    case Role::kController: return "controller";
    case Role::kViewer: return "viewer";
  }
  return "viewer";
}

v1::Role role_to_proto(Role role) {
  switch (role) {
    case Role::kOwner: return v1::ROLE_OWNER;
    case Role::kController: return v1::ROLE_CONTROLLER;
    case Role::kViewer: return v1::ROLE_VIEWER;
  }
  return v1::ROLE_VIEWER;
}

// ---- InputMarks ----

void Session::InputMarks::push(InputMark mark) {
  if (size_ == kCapacity) {
    // Merge the two oldest marks: the frame that would have reflected the older one now reports
    // the one before it, a slight under-report only when a client floods inputs.
    const std::size_t second = (head_ + 1) % kCapacity;
    marks_[second].version = std::max(marks_[second].version, marks_[head_].version);
    head_ = second;
    --size_;
  }
  marks_[(head_ + size_) % kCapacity] = mark;
  ++size_;
}

std::uint64_t Session::InputMarks::reflected_by(std::uint64_t version, std::uint64_t fallback,
                                               std::int64_t* oldest_received_ns) {
  std::uint64_t seq = fallback;
  if (oldest_received_ns != nullptr) *oldest_received_ns = 0;
  while (size_ > 0 && marks_[head_].version <= version) {
    seq = marks_[head_].seq;
    if (oldest_received_ns != nullptr && *oldest_received_ns == 0) *oldest_received_ns = marks_[head_].received_ns;
    head_ = (head_ + 1) % kCapacity;
    --size_;
  }
  return seq;
}

// ---- construction ----

std::shared_ptr<Session> Session::create(std::string id, SessionTokens tokens, std::uint64_t render_key,
                                         SessionDataset dataset, Executor executor, SessionServices services,
                                         SessionOptions options, std::optional<core::Scene> scene) {
  std::shared_ptr<Session> session(new Session(std::move(id), std::move(tokens), render_key, std::move(dataset),
                                               std::move(executor), std::move(services), std::move(options),
                                               std::move(scene)));
  asio::post(session->strand_, [session] { session->start_selection(); });
  return session;
}

Session::Session(std::string id, SessionTokens tokens, std::uint64_t render_key, SessionDataset dataset,
                 Executor executor, SessionServices services, SessionOptions options,
                 std::optional<core::Scene> scene)
    : id_(std::move(id)),
      tokens_(std::move(tokens)),
      render_key_(render_key),
      dataset_(std::move(dataset)),
      strand_(asio::make_strand(executor)),
      services_(std::move(services)),
      options_(std::move(options)),
      resolution_(options_.quality.min_scale),
      width_(options_.default_width),
      height_(options_.default_height),
      still_timer_(strand_),
      encode_retry_timer_(strand_),
      render_retry_timer_(strand_),
      save_timer_(strand_),
      playback_timer_(strand_),
      timepoint_retry_timer_(strand_),
      quality_(options_.quality),
      mask_save_timer_(strand_) {
  dataset_channels_ = static_cast<int>(dataset_.timepoint ? dataset_.timepoint->channels.size() : 0);
  scene_ = scene ? std::move(*scene) : initial_scene(dataset_, width_, height_);
  tier_ = stream::QualityTier::kStill;
  // A restored scene may show a later timepoint than the one loaded: load it on first join.
  const int count = dataset_.dataset->info().timepoint_count;
  const int saved_timepoint = scene_.timepoint;
  scene_.timepoint = dataset_.timepoint ? dataset_.timepoint->index : 0;
  if (saved_timepoint != scene_.timepoint && saved_timepoint >= 0 && saved_timepoint < count) {
    wanted_timepoint_ = saved_timepoint;
  }
}

Session::~Session() = default;

std::optional<Role> Session::role_for_token(std::string_view token) const {
  // Compare against every role so the time taken does not reveal which (if any) matched.
  const bool owner = tokens_equal(token, tokens_.owner);
  const bool controller = tokens_equal(token, tokens_.controller);
  const bool viewer = tokens_equal(token, tokens_.viewer);
  if (token.empty()) return std::nullopt;
  if (owner) return Role::kOwner;
  if (controller) return Role::kController;
  if (viewer) return Role::kViewer;
  return std::nullopt;
}

void Session::join(JoinRequest request) {
  asio::post(strand_, [self = shared_from_this(), request = std::move(request)]() mutable {
    self->do_join(std::move(request));
  });
}

void Session::leave(ClientId id) {
  asio::post(strand_, [self = shared_from_this(), id] { self->do_leave(id); });
}

void Session::handle(ClientId id, v1::ClientMessage message) {
  asio::post(strand_, [self = shared_from_this(), id, message = std::move(message)]() mutable {
    self->do_handle(id, std::move(message));
  });
}

void Session::close() {
  asio::post(strand_, [self = shared_from_this()] { self->do_close(); });
}

SessionStats Session::stats() const {
  SessionStats s;
  s.renders_submitted = renders_submitted_.load();
  s.frames_encoded = frames_encoded_.load();
  s.frames_sent = frames_sent_.load();
  s.duplicate_frames = duplicate_frames_.load();
  s.frames_superseded = frames_superseded_.load();
  s.clients = client_count_.load();
  return s;
}

// ---- strand: clients ----

Session::ClientState* Session::find_client(ClientId id) {
  for (auto& client : clients_) {
    if (client.id == id) return &client;
  }
  return nullptr;
}

void Session::send_control(ClientState& client, OutboundMessage message) { client.sink->send(std::move(message)); }

void Session::send_error(ClientState& client, core::Error error, std::uint64_t request_seq) {
  send_control(client, error_message(error, request_seq));
}

void Session::do_join(JoinRequest request) {
  if (closed_) {
    request.sink->send(error_message(core::make_error(core::ErrorCode::kNotFound, "session closed"), request.hello_seq));
    return;
  }
  if (clients_.size() >= options_.max_clients) {
    request.sink->send(error_message(
        core::make_error(core::ErrorCode::kResourceExhausted, "session has too many clients"), request.hello_seq));
    return;
  }
  ClientState& client = clients_.emplace_back();
  client.id = request.id;
  client.sink = std::move(request.sink);
  client.role = request.role;
  client.name = std::move(request.name);
  client_count_.store(clients_.size());

  v1::ServerMessage welcome_message;
  auto* welcome = welcome_message.mutable_welcome();
  welcome->set_session_id(id_);
  welcome->set_token(request.token);
  welcome->set_role(role_to_proto(client.role));
  welcome->set_server_version(services_.server_version);
  if (services_.renderer != nullptr) {
    const auto& gpu = services_.renderer->gpu_info();
    welcome->set_renderer(gpu.vendor + " / " + gpu.renderer);
  }
  dataset_info_to_proto(dataset_.dataset->info(), welcome->mutable_dataset());
  scene_to_proto(scene_, dataset_.name, welcome->mutable_scene());
  welcome->set_protocol_version(1);
  welcome->set_client_id(client.id);
  send_control(client, control_message(welcome_message));
  resume_time_on_join();
  send_histograms(&client);
  log(LogLevel::kInfo, "session", "client joined",
      {{"session", id_}, {"client", std::to_string(client.id)}, {"role", role_name(client.role)}, {"name", client.name}});

  const ClientId id = client.id;
  if (request.viewport) {
    v1::Viewport viewport;
    viewport.set_view_id(kViewId);
    viewport.set_width(request.viewport->first);
    viewport.set_height(request.viewport->second);
    apply_viewport(client, request.hello_seq, viewport, false);
  }
  // A late joiner sees the current picture at once; `client` may have moved, so look it up again.
  if (ClientState* joined = find_client(id); joined != nullptr && last_frame_) {
    send_frame(*joined, *last_frame_, 0);
  }
  if (ClientState* joined = find_client(id); joined != nullptr && labels_.set.id != 0) send_label_state(*joined, true);
  if (ClientState* joined = find_client(id); joined != nullptr) send_quality(*joined);
  broadcast_presence();
  request_render();
}

void Session::do_leave(ClientId id) {
  auto it = std::find_if(clients_.begin(), clients_.end(), [&](const ClientState& c) { return c.id == id; });
  if (it == clients_.end()) return;
  log(LogLevel::kInfo, "session", "client left", {{"session", id_}, {"client", std::to_string(id)}});
  forget_workbench_client(id);
  const bool had_viewport = it->viewport.has_value();
  close_own_view(*it);
  if (presenter_ == id) presenter_ = 0;
  clients_.erase(it);
  client_count_.store(clients_.size());
  if (had_viewport) update_render_size();
  broadcast_presence();
}

void Session::do_close() {
  if (closed_) return;
  save_now();
  save_masks_now();
  closed_ = true;
  save_timer_.cancel();
  mask_save_timer_.cancel();
  still_timer_.cancel();
  encode_retry_timer_.cancel();
  render_retry_timer_.cancel();
  if (labels_.job.cancelled) labels_.job.cancelled->store(true);
  stop_dataset_load();
  playback_timer_.cancel();
  timepoint_retry_timer_.cancel();
  if (services_.renderer != nullptr) services_.renderer->forget(render_key_);
  close_workbench();
  for (auto& client : clients_) {
    close_own_view(client);
    client.sink->close();
  }
  clients_.clear();
  client_count_.store(0);
  pending_encode_.reset();
}

void Session::do_handle(ClientId id, v1::ClientMessage message) {
  ClientState* client = find_client(id);
  if (client == nullptr || closed_) return;
  const std::uint64_t seq = message.seq();
  switch (message.msg_case()) {
    case v1::ClientMessage::kCamera: apply_camera(*client, seq, message.camera()); break;
    case v1::ClientMessage::kSetChannelParams: apply_channel_params(*client, seq, message.set_channel_params()); break;
    case v1::ClientMessage::kSetViewParams: apply_view_params(*client, seq, message.set_view_params()); break;
    case v1::ClientMessage::kViewport: apply_viewport(*client, seq, message.viewport()); break;
    case v1::ClientMessage::kSetGroups: apply_groups(*client, seq, message.set_groups()); break;
    case v1::ClientMessage::kSetViewLayout: apply_view_layout(*client, seq, message.set_view_layout()); break;
    case v1::ClientMessage::kFrameAck: acknowledge(*client, message.frame_ack()); break;
    case v1::ClientMessage::kPing: {
      v1::ServerMessage pong;
      pong.mutable_pong()->set_client_time_ms(message.ping().client_time_ms());
      send_control(*client, control_message(pong));
      break;
    }
    case v1::ClientMessage::kRunBrainbow:
    case v1::ClientMessage::kRunTracking:
    case v1::ClientMessage::kHighlightComponent:
    case v1::ClientMessage::kSetLabelDisplay:
    case v1::ClientMessage::kRequestComponents:
    case v1::ClientMessage::kRequestLabelCsv:
    case v1::ClientMessage::kRunSelectionComponents: handle_label_message(*client, seq, message); break;
    case v1::ClientMessage::kCancelJob:
      if (cancel_workbench_job(*client, seq, message.cancel_job().job_id())) break;  // movie exports: workbench_handler.cpp
      if (cancel_dataset_load(*client, seq, message.cancel_job().job_id())) break;   // dataset_handler.cpp
      if (!may_change_scene(client->role)) {
        send_error(*client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot cancel jobs"), seq);
      } else if (!cancel_label_job(message.cancel_job().job_id()) &&
                 !cancel_selection_job(message.cancel_job().job_id())) {
        send_error(*client, core::make_error(core::ErrorCode::kNotFound, "no such job"), seq);
      }
      break;
    case v1::ClientMessage::kListDatasets: list_datasets(*client, seq); break;
    case v1::ClientMessage::kOpenDataset: open_dataset(*client, seq, message.open_dataset()); break;
    case v1::ClientMessage::kSetTimepoint: set_timepoint(*client, seq, message.set_timepoint()); break;
    case v1::ClientMessage::kPlayback: apply_playback(*client, seq, message.playback()); break;
    case v1::ClientMessage::kGrantControl:
    case v1::ClientMessage::kRevokeControl:
    case v1::ClientMessage::kTakeControl:
    case v1::ClientMessage::kSetPresenter:
    case v1::ClientMessage::kSetFollow:
    case v1::ClientMessage::kClientSettings: handle_session_control(*client, message); break;
    case v1::ClientMessage::kBrush: handle_brush(*client, seq, message.brush()); break;
    case v1::ClientMessage::kSelectionCommand: handle_selection_command(*client, seq, message.selection_command()); break;
    case v1::ClientMessage::kChannelCalculation:
      handle_channel_calculation(*client, seq, message.channel_calculation());
      break;
    case v1::ClientMessage::kProbe:
    case v1::ClientMessage::kRequestStill:
    case v1::ClientMessage::kExportMovie: handle_workbench(*client, seq, message); break;
    case v1::ClientMessage::kHello: send_error(*client, invalid("already joined a session"), seq); break;
    case v1::ClientMessage::MSG_NOT_SET: send_error(*client, invalid("message has no content"), seq); break;
  }
}

// ---- strand: scene changes ----

void Session::apply_camera(ClientState& client, std::uint64_t seq, const v1::Camera& message) {
  if (move_own_camera(client, seq, message)) return;
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot move the camera"), seq);
  }
  if (auto allowed = may_move_shared_camera(client); !allowed) return send_error(client, allowed.error(), seq);
  core::ViewParams* target = view_by_id(message.view_id());  // SPEC §3 views of the layout
  if (target == nullptr) return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such view"), seq);
  auto camera = camera_from_proto(message, target->camera);
  if (!camera) return send_error(client, camera.error(), seq);
  if (same_camera(*camera, target->camera)) return;
  set_view_camera(*target, *camera);
  note_change(&client, seq, true);
}

void Session::apply_channel_params(ClientState& client, std::uint64_t seq, const v1::SetChannelParams& set) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot change channels"), seq);
  }
  if (set.channel_index() >= scene_.channels.size()) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such channel"), seq);
  }
  auto params = channel_params_from_proto(set.params());
  if (!params) return send_error(client, params.error(), seq);
  auto& channel = scene_.channels[set.channel_index()];
  if (!set.params().has_tone()) params->tone = channel.tone;  // a client that does not send tone keeps it
  if (same_channel(*params, channel)) return;
  core::apply_channel_params(scene_, static_cast<int>(set.channel_index()), *params);  // + group sync (SPEC §3)
  note_change(&client, seq, true);
}

void Session::apply_view_params(ClientState& client, std::uint64_t seq, const v1::SetViewParams& set) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot change the view"), seq);
  }
  core::ViewParams* target = view_by_id(set.params().view_id());  // SPEC §3 views of the layout
  if (target == nullptr) return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such view"), seq);
  auto view = view_params_from_proto(set.params(), *target);
  if (!view) return send_error(client, view.error(), seq);
  if (client.own_view && target == &scene_.view) {
    // An independent client's camera is its own; the rest of the view is shared.
    if (!same_camera(view->camera, client.own_view->camera())) client.own_view->set_camera(seq, view->camera);
    view->camera = scene_.view.camera;
  } else if (!same_camera(view->camera, target->camera)) {
    if (auto allowed = may_move_shared_camera(client); !allowed) return send_error(client, allowed.error(), seq);
  }
  if (same_view(*view, *target)) return;
  const core::Camera camera = view->camera;
  const bool moved = !same_camera(camera, target->camera);
  *target = *view;
  if (moved) set_view_camera(*target, camera);
  note_change(&client, seq, true);
}

void Session::apply_viewport(ClientState& client, std::uint64_t seq, const v1::Viewport& viewport,
                             bool interactive) {
  if (viewport.view_id() != kViewId) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such view"), seq);
  }
  const auto max = static_cast<std::uint32_t>(options_.max_viewport);
  if (viewport.width() == 0 || viewport.height() == 0 || viewport.width() > max || viewport.height() > max) {
    return send_error(client, invalid("viewport must be between 1 and " + std::to_string(max) + " pixels per side"), seq);
  }
  client.viewport = std::pair<int, int>(static_cast<int>(viewport.width()), static_cast<int>(viewport.height()));
  client.viewport_order = ++viewport_counter_;
  if (client.own_view) return client.own_view->set_viewport(seq, client.viewport->first, client.viewport->second);
  const int old_width = width_;
  const int old_height = height_;
  update_render_size();
  if (width_ != old_width || height_ != old_height) {
    // The image changes but the scene does not: a new version, no new revision.
    version_++;
    // Hello's size is no interaction: it stays out of the input-to-frame histogram.
    client.unreflected.push({version_, seq, interactive ? steady_now_ns() : 0});
    if (interactive && quality_.tier_switching) {
      tier_ = stream::QualityTier::kInteractive;
      arm_still_timer();
    }
    request_render();
  }
}

void Session::update_render_size() {
  // The newest viewport of a client that may steer the view wins; viewers' sizes count only when
  // nobody else has one (a viewer's small window must not shrink everyone's picture).
  const ClientState* chosen = nullptr;
  for (const auto& c : clients_) {
    if (!c.viewport || c.own_view) continue;  // an independent client's size is its own
    if (chosen == nullptr) {
      chosen = &c;
      continue;
    }
    const bool c_steers = may_change_scene(c.role);
    const bool chosen_steers = may_change_scene(chosen->role);
    if ((c_steers && !chosen_steers) || (c_steers == chosen_steers && c.viewport_order > chosen->viewport_order)) {
      chosen = &c;
    }
  }
  if (chosen == nullptr) return;
  double w = chosen->viewport->first;
  double h = chosen->viewport->second;
  const double cap = options_.max_render_size;
  const double shrink = std::min({1.0, cap / w, cap / h});
  width_ = std::max(1, static_cast<int>(std::lround(w * shrink)));
  height_ = std::max(1, static_cast<int>(std::lround(h * shrink)));
}

void Session::note_change(ClientState* client, std::uint64_t seq, bool is_input) {
  scene_.revision++;
  version_++;
  if (client != nullptr) client->unreflected.push({version_, seq, steady_now_ns()});
  if (is_input && quality_.tier_switching) {
    tier_ = stream::QualityTier::kInteractive;
    arm_still_timer();
  }
  notify_independent_views(client, seq, is_input);
  broadcast_scene_state(client != nullptr ? client->id : 0);
  schedule_save();
  request_render();
}

void Session::schedule_save() {
  if (services_.store == nullptr || save_scheduled_) return;
  save_scheduled_ = true;
  save_timer_.expires_after(options_.save_delay);
  save_timer_.async_wait([weak = weak_from_this()](const boost::system::error_code& ec) {
    if (ec) return;
    if (auto self = weak.lock()) self->save_now();
  });
}

void Session::save_now() {
  save_scheduled_ = false;
  if (services_.store == nullptr || closed_) return;
  v1::SavedSession saved;
  saved.set_session_id(id_);
  saved.set_owner_token(tokens_.owner);
  saved.set_controller_token(tokens_.controller);
  saved.set_viewer_token(tokens_.viewer);
  scene_to_proto(scene_, dataset_.name, saved.mutable_scene());
  // Derived channels live only as long as the process (the saved scene matches the dataset).
  if (const int extra = saved.scene().channels_size() - dataset_channels_; extra > 0) {
    saved.mutable_scene()->mutable_channels()->DeleteSubrange(dataset_channels_, extra);
  }
  saved.set_saved_unix_ms(static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count()));
  services_.store->save(std::move(saved));  // written by the store's thread, latest wins
}

void Session::broadcast_scene_state(ClientId except) {
  if (clients_.size() < 2) return;
  v1::ServerMessage message;
  scene_to_proto(scene_, dataset_.name, message.mutable_scene_state()->mutable_scene());
  const OutboundMessage state = control_message(message);
  for (auto& client : clients_) {
    if (client.id != except) send_control(client, state);
  }
}

void Session::arm_still_timer() {
  still_timer_.expires_after(quality_.still_delay);
  still_timer_.async_wait([weak = weak_from_this()](const boost::system::error_code& ec) {
    if (ec) return;  // re-armed by newer input, or the session closed
    auto self = weak.lock();
    if (!self || self->closed_ || self->tier_ == stream::QualityTier::kStill) return;
    self->tier_ = stream::QualityTier::kStill;
    self->version_++;
    self->request_render();
  });
}

void Session::acknowledge(ClientState& client, const v1::FrameAck& ack) {
  if (ack.view_id() != kViewId) return;
  if (client.own_view) return client.own_view->acknowledge(ack);
  // Acks are cumulative: a frame replaced in a transport queue is never acked by itself.
  const std::int64_t now_ns = steady_now_ns();
  int kept = 0;
  for (int i = 0; i < client.in_flight_count; ++i) {
    if (client.in_flight[i] > ack.seq()) {
      client.in_flight_input_ns[kept] = client.in_flight_input_ns[i];
      client.in_flight[kept++] = client.in_flight[i];
    } else if (client.in_flight_input_ns[i] != 0 && services_.metrics) {
      services_.metrics->input_to_frame_ms.observe(static_cast<double>(now_ns - client.in_flight_input_ns[i]) / 1e6);
    }
  }
  client.in_flight_count = kept;
  if (client.pending && client.in_flight_count < options_.max_unacked_frames) {
    FrameParts frame = std::move(*client.pending);
    client.pending.reset();
    send_frame(client, frame, client.pending_input_seq, std::exchange(client.pending_input_ns, 0));
  }
}

// ---- strand: render -> encode -> fan-out ----

void Session::request_render() {
  if (closed_ || clients_.empty() || render_in_flight_ || rendered_version_ == version_) return;
  if (services_.renderer == nullptr || !dataset_.timepoint) return;
  RenderMeta meta;
  meta.version = version_;
  meta.scene_revision = scene_.revision;
  meta.tier = tier_;
  meta.scale = tier_ == stream::QualityTier::kInteractive ? resolution_.scale() : 1.0;
  meta.timepoint = scene_.timepoint;

  render::RenderJob job;
  job.timepoint = dataset_.timepoint;
  note_shown_timepoint(job.timepoint);
  job.scene = scene_;
  if (meta.tier == stream::QualityTier::kInteractive) apply_interactive_tier(job, quality_.interactive_step_factor);
  if (scene_.playback.playing && dataset_.stored) {
    // The next timepoint's streamed bricks are read ahead after this frame (issue #9 p3).
    const int count = dataset_.dataset->info().timepoint_count;
    const int next = scene_.timepoint + 1 < count ? scene_.timepoint + 1 : (scene_.playback.loop ? 0 : -1);
    if (next >= 0 && next != scene_.timepoint) job.prefetch_timepoint = dataset_.stored->cached(next);
  }
  job.width = std::max(1, static_cast<int>(std::lround(width_ * meta.scale)));
  job.height = std::max(1, static_cast<int>(std::lround(height_ * meta.scale)));
  job.on_done = on_strand_while_alive(
      weak_from_this(), strand_, [meta](Session& self, core::Result<std::shared_ptr<const render::RenderedImage>> result) {
        self.on_rendered(meta, std::move(result));
      });
  render_in_flight_ = true;
  rendered_version_ = version_;
  renders_submitted_++;
  services_.renderer->submit(render_key_, std::move(job));
}

void Session::on_rendered(RenderMeta meta, core::Result<std::shared_ptr<const render::RenderedImage>> result) {
  render_in_flight_ = false;
  if (closed_) return;
  if (!result && result.error().code == core::ErrorCode::kResourceExhausted) {
    // The render queue is full (many busy sessions): try again shortly with the newest state.
    rendered_version_ = 0;
    retry_after(render_retry_timer_, kRenderRetryDelay, weak_from_this(), [](Session& self) { self.request_render(); });
    return;
  }
  if (!result) {
    log(LogLevel::kError, "session", "render failed", {{"session", id_}, {"detail", result.error().message}});
    for (auto& client : clients_) {
      send_error(client, core::make_error(core::ErrorCode::kGpu, "rendering failed"), 0);
    }
  } else {
    pending_encode_ = PendingEncode{std::move(*result), meta};  // latest wins
    try_encode();
  }
  request_render();
}

void Session::try_encode() {
  if (closed_ || encode_in_flight_ || !pending_encode_ || services_.encoders == nullptr) return;
  const PendingEncode& pending = *pending_encode_;
  stream::EncodeTask task = encode_task(
      pending.image, pending.meta.tier == stream::QualityTier::kInteractive ? quality_.interactive : quality_.still);
  task.on_done = on_strand_while_alive(
      weak_from_this(), strand_,
      [meta = pending.meta, image = pending.image](Session& self, core::Result<stream::EncodedFrame> result) {
        self.on_encoded(meta, image, std::move(result));
      });
  if (!services_.encoders->try_submit(std::move(task))) {
    // The shared pool is full (other sessions are busy): retry shortly, keeping the newest image.
    retry_after(encode_retry_timer_, kEncodeRetryDelay, weak_from_this(), [](Session& self) { self.try_encode(); });
    return;
  }
  encode_in_flight_ = true;
  pending_encode_.reset();
}

void Session::on_encoded(RenderMeta meta, std::shared_ptr<const render::RenderedImage> image,
                         core::Result<stream::EncodedFrame> result) {
  encode_in_flight_ = false;
  if (closed_) return;
  if (!result) {
    log(LogLevel::kError, "session", "encode failed", {{"session", id_}, {"detail", result.error().message}});
  } else if (meta.version > fanned_version_) {
    frames_encoded_++;
    const double frame_ms = image->render_ms + result->encode_ms;
    if (meta.tier == stream::QualityTier::kInteractive) {
      resolution_.record(frame_ms, meta.scale, quality_.frame_budget_ms);
    }
    observe_encoded_frame(services_.metrics.get(), *image, *result);
    fanned_version_ = meta.version;
    if (dedup_.is_duplicate(result->jpeg)) {
      duplicate_frames_++;
    } else {
      const FrameMeta frame =
          encoded_frame_meta({kViewId, ++frame_seq_, meta.scene_revision, meta.tier, meta.timepoint}, *image, *result);
      last_frame_ = make_frame_parts(frame, result->jpeg);
      fan_out(*last_frame_);
    }
  }
  try_encode();
}

void Session::fan_out(const FrameParts& frame) {
  for (auto& client : clients_) {
    if (client.own_view) continue;  // looking around independently: frames come from its own view
    std::int64_t input_ns = 0;
    client.reflected_seq = client.unreflected.reflected_by(fanned_version_, client.reflected_seq, &input_ns);
    if (client.in_flight_count < options_.max_unacked_frames) {
      send_frame(client, frame, client.reflected_seq, input_ns);
    } else {
      if (client.pending) frames_superseded_++;
      client.pending = frame;
      client.pending_input_seq = client.reflected_seq;
      if (client.pending_input_ns == 0) client.pending_input_ns = input_ns;  // the oldest unshown input
    }
  }
}

void Session::send_frame(ClientState& client, const FrameParts& frame, std::uint64_t input_seq,
                         std::int64_t input_received_ns) {
  if (client.in_flight_count < static_cast<int>(client.in_flight.size())) {
    client.in_flight_input_ns[client.in_flight_count] = input_received_ns;
    client.in_flight[client.in_flight_count++] = frame.meta.seq;
  }
  frames_sent_++;
  client.sink->send(frame_message(frame, input_seq));
}

}  // namespace fluocast::session
