#include "session/session_registry.hpp"

#include "session/log.hpp"
#include "session/tokens.hpp"

namespace fluocast::session {

SessionRegistry::SessionRegistry(Session::Executor executor, SessionServices services, SessionDataset dataset,
                                 RegistryOptions options)
    : executor_(std::move(executor)),
      services_(std::move(services)),
      dataset_(std::move(dataset)),
      options_(std::move(options)) {}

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
