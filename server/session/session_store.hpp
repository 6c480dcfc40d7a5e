#pragma once
// Persistence of sessions in a state directory (--state-dir). One file per session,
// `<id>.session`, holding a protobuf SavedSession. Writes are atomic: write a temporary file,
// fsync it, rename it over the old one, fsync the directory, so a crash (kill -9 included) leaves
// either the old or the new state, never a torn file. Saves are handed to one writer thread,
// latest wins per session, so no io or render thread ever waits for the disk.
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/result.hpp"
#include "fluocast/v1/fluocast.pb.h"

namespace fluocast::session {

class SessionStore {
 public:
  // Creates the directory (mode 0700) when missing.
  static core::Result<std::unique_ptr<SessionStore>> open(const std::filesystem::path& directory);
  ~SessionStore();  // writes what is still pending, then joins the writer
  SessionStore(const SessionStore&) = delete;
  SessionStore& operator=(const SessionStore&) = delete;

  // Queues a save (replacing an older pending save of the same session). Thread-safe.
  void save(fluocast::v1::SavedSession session);
  // Writes one session now on the calling thread (tests, shutdown paths).
  core::Status write_now(const fluocast::v1::SavedSession& session);
  // Blocks until every queued save is on disk.
  void flush();
  // Every readable saved session; unreadable files are skipped and reported in `skipped`.
  std::vector<fluocast::v1::SavedSession> load_all(std::vector<std::string>* skipped = nullptr) const;

  std::uint64_t writes() const;

 private:
  explicit SessionStore(std::filesystem::path directory);
  void run();

  const std::filesystem::path directory_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable idle_;
  std::map<std::string, fluocast::v1::SavedSession> pending_;
  bool writing_ = false;
  bool stopping_ = false;
  std::uint64_t writes_ = 0;
  std::thread writer_;
};

// Session ids are hex; anything else is refused before it becomes part of a file name.
bool is_valid_session_id(const std::string& id);

}  // namespace fluocast::session
