#include "session/session_registry.hpp"

#include "session/dataset_catalog.hpp"
#include "session/log.hpp"
#include "session/scene_codec.hpp"
#include "session/tokens.hpp"

namespace fluocast::session {

SessionRegistry::SessionRegistry(Session::Executor executor, SessionServices services, SessionDataset dataset,
                                 RegistryOptions options)
    : executor_(std::move(executor)),
      services_(std::move(services)),
      dataset_(std::move(dataset)),
      options_(std::move(options)) {
  // Every session of the process feeds one set of histograms (GET /metrics).
  if (!services_.metrics) services_.metrics = std::make_shared<SessionMetrics>();
}

SessionRegistry::~SessionRegistry() { close_all(); }

core::Result<JoinTicket> SessionRegistry::create_session() {
  auto id = random_token();
  auto owner = random_token();
  auto controller = random_token();
  auto viewer = random_token();
  if (!id || !owner || !controller || !viewer) {
    return core::make_error(core::ErrorCode::kInternal, "could not create session tokens");
  }
  std::lock_guard lock(mutex_);
  if (sessions_.size() >= options_.max_sessions) {
    return core::make_error(core::ErrorCode::kResourceExhausted, "server has too many sessions");
  }
  auto session = Session::create(*id, SessionTokens{*owner, *controller, *viewer}, next_render_key_++, dataset_,
                                 executor_, services_, options_.session);
  sessions_.emplace(*id, session);
  log(LogLevel::kInfo, "session", "session created", {{"session", *id}});
  return JoinTicket{std::move(session), Role::kOwner, *owner};
}

core::Result<JoinTicket> SessionRegistry::find(std::string_view id, std::string_view token) const {
  auto session = find_by_id(id);
  if (session) {
    if (auto role = session->role_for_token(token)) return JoinTicket{session, *role, std::string(token)};
  }
  return core::make_error(core::ErrorCode::kPermissionDenied, "no session with this id and token");
}

std::shared_ptr<Session> SessionRegistry::find_by_id(std::string_view id) const {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(std::string(id));
  return it == sessions_.end() ? nullptr : it->second;
}

bool SessionRegistry::token_is_valid(std::string_view token) const {
  if (token.empty()) return false;
  std::lock_guard lock(mutex_);
  bool valid = false;
  // No early exit: the time taken does not depend on which session (if any) matched.
  for (const auto& [id, session] : sessions_) valid = session->role_for_token(token).has_value() || valid;
  return valid;
}

std::size_t SessionRegistry::restore() {
  if (services_.store == nullptr) return 0;
  std::vector<std::string> unreadable;
  auto saved_sessions = services_.store->load_all(&unreadable);
  for (const auto& name : unreadable) log(LogLevel::kWarning, "session", "unreadable state file skipped", {{"file", name}});
  std::size_t restored = 0;
  for (auto& saved : saved_sessions) {
    SessionDataset dataset = dataset_;
    if (saved.scene().dataset() != dataset_.name) {
      // A session that had opened another dataset reopens it (start-up: blocking is fine).
      auto reopened = services_.catalog != nullptr
                          ? services_.catalog->open(saved.scene().dataset())
                          : core::Result<SessionDataset>(core::make_error(core::ErrorCode::kNotFound, "no data roots"));
      if (!reopened) {
        log(LogLevel::kWarning, "session", "saved session's dataset cannot be opened, skipped",
            {{"session", saved.session_id()}, {"detail", reopened.error().message}});
        continue;
      }
      dataset = std::move(*reopened);
    }
    auto scene = scene_from_proto(saved.scene(), dataset.dataset->info().channel_count);
    if (!scene) {
      log(LogLevel::kWarning, "session", "saved session has an invalid scene, skipped",
          {{"session", saved.session_id()}, {"detail", scene.error().message}});
      continue;
    }
    std::lock_guard lock(mutex_);
    if (sessions_.size() >= options_.max_sessions || sessions_.count(saved.session_id()) != 0) continue;
    auto session = Session::create(saved.session_id(),
                                   SessionTokens{saved.owner_token(), saved.controller_token(), saved.viewer_token()},
                                   next_render_key_++, std::move(dataset), executor_, services_, options_.session, std::move(*scene));
    sessions_.emplace(saved.session_id(), std::move(session));
    ++restored;
  }
  if (restored > 0) log(LogLevel::kInfo, "session", "sessions restored", {{"count", std::to_string(restored)}});
  return restored;
}

SessionStats SessionRegistry::totals() const {
  std::lock_guard lock(mutex_);
  SessionStats total;
  for (const auto& [id, session] : sessions_) {
    const auto s = session->stats();
    total.renders_submitted += s.renders_submitted;
    total.frames_encoded += s.frames_encoded;
    total.frames_sent += s.frames_sent;
    total.duplicate_frames += s.duplicate_frames;
    total.frames_superseded += s.frames_superseded;
    total.clients += s.clients;
  }
  return total;
}

std::size_t SessionRegistry::session_count() const {
  std::lock_guard lock(mutex_);
  return sessions_.size();
}

std::size_t SessionRegistry::client_count() const {
  std::lock_guard lock(mutex_);
  std::size_t total = 0;
  for (const auto& [id, session] : sessions_) total += session->stats().clients;
  return total;
}

void SessionRegistry::close_all() {
  std::lock_guard lock(mutex_);
  for (auto& [id, session] : sessions_) session->close();
  sessions_.clear();
}

}  // namespace fluocast::session
