#pragma once
// All live sessions of the process, by id. Creating a session draws a fresh id and one token per
// role; joining needs the id and a token of that session (compared in constant time). Thread-safe:
// the lock is held only for the map lookups at Hello time, never while sending or rendering.
#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>

#include "core/result.hpp"
#include "session/session.hpp"

namespace fluocast::session {

struct RegistryOptions {
  std::size_t max_sessions = 256;
  SessionOptions session;
};

struct JoinTicket {
  std::shared_ptr<Session> session;
  Role role = Role::kViewer;
  std::string token;
};

class SessionRegistry {
 public:
  SessionRegistry(Session::Executor executor, SessionServices services, SessionDataset dataset,
                  RegistryOptions options);
  ~SessionRegistry();
  SessionRegistry(const SessionRegistry&) = delete;
  SessionRegistry& operator=(const SessionRegistry&) = delete;

  // A new session on the default dataset; the ticket carries the owner token.
  core::Result<JoinTicket> create_session();
  // kPermissionDenied for an unknown id or a wrong token (the same answer, so ids cannot be probed).
  core::Result<JoinTicket> find(std::string_view id, std::string_view token) const;
  std::shared_ptr<Session> find_by_id(std::string_view id) const;
  // True when `token` grants any role in any live session (the dataset listing API needs one).
  bool token_is_valid(std::string_view token) const;

  // Recreates the sessions saved in the services' store (same ids, tokens and scene). Saved
  // sessions of another dataset or with invalid scenes are skipped and logged. Returns how many.
  std::size_t restore();

  std::size_t session_count() const;
  SessionStats totals() const;  // summed over live sessions
  std::size_t client_count() const;
  // Render / encode / input-to-frame / frame-size histograms of all sessions (never null).
  const SessionMetrics& metrics() const { return *services_.metrics; }
  DownloadStore* downloads() const { return services_.downloads; }  // GET /api/downloads/TOKEN
  // The render thread the sessions share (null in tests without one): GET /metrics reads its counters.
  const render::RenderThread* renderer() const { return services_.renderer; }
  DatasetCatalog* catalog() const { return services_.catalog; }  // null without --data-root
  // Closes every session (shutdown).
  void close_all();

 private:
  Session::Executor executor_;
  SessionServices services_;
  SessionDataset dataset_;
  RegistryOptions options_;
  mutable std::mutex mutex_;
  std::unordered_map<std::string, std::shared_ptr<Session>> sessions_;
  std::uint64_t next_render_key_ = 1;
};

}  // namespace fluocast::session
