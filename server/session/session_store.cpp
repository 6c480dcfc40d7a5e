#include "session/session_store.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <fstream>
#include <iterator>

#include "session/log.hpp"

namespace fluocast::session {

namespace fs = std::filesystem;

namespace {

constexpr const char* kExtension = ".session";

// write(2) everything or fail.
bool write_all(int fd, const std::string& bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

bool is_valid_session_id(const std::string& id) {
  return !id.empty() && id.size() <= 64 &&
         std::all_of(id.begin(), id.end(), [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

core::Result<std::unique_ptr<SessionStore>> SessionStore::open(const fs::path& directory) {
  std::error_code ec;
  if (!fs::exists(directory, ec)) {
    fs::create_directories(directory, ec);
    if (ec) return core::make_error(core::ErrorCode::kIo, "cannot create the state directory");
    fs::permissions(directory, fs::perms::owner_all, fs::perm_options::replace, ec);
  }
  if (!fs::is_directory(directory, ec)) return core::make_error(core::ErrorCode::kIo, "state directory is not a directory");
  if (::access(directory.c_str(), W_OK) != 0) return core::make_error(core::ErrorCode::kIo, "state directory is not writable");
  return std::unique_ptr<SessionStore>(new SessionStore(directory));
}

SessionStore::SessionStore(fs::path directory) : directory_(std::move(directory)) {
  writer_ = std::thread([this] { run(); });
}

SessionStore::~SessionStore() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  writer_.join();
}

void SessionStore::save(fluocast::v1::SavedSession session) {
  {
    std::lock_guard lock(mutex_);
    std::string id = session.session_id();
    pending_[id] = std::move(session);
  }
  wake_.notify_all();
}

void SessionStore::flush() {
  std::unique_lock lock(mutex_);
  idle_.wait(lock, [&] { return pending_.empty() && !writing_; });
}

std::uint64_t SessionStore::writes() const {
  std::lock_guard lock(mutex_);
  return writes_;
}

void SessionStore::run() {
  std::unique_lock lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stopping_ || !pending_.empty(); });
    if (pending_.empty() && stopping_) return;
    auto node = pending_.extract(pending_.begin());
    writing_ = true;
    lock.unlock();
    if (auto status = write_now(node.mapped()); !status) {
      log(LogLevel::kError, "session", "saving session failed",
          {{"session", node.key()}, {"detail", status.error().message}});
    }
    lock.lock();
    writing_ = false;
    ++writes_;
    if (pending_.empty()) idle_.notify_all();
  }
}

core::Status SessionStore::write_now(const fluocast::v1::SavedSession& session) {
  if (!is_valid_session_id(session.session_id())) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "session id is not valid for a file name");
  }
  std::string bytes;
  if (!session.SerializeToString(&bytes)) return core::make_error(core::ErrorCode::kInternal, "cannot serialize session");
  const fs::path final_path = directory_ / (session.session_id() + kExtension);
  const fs::path temp_path = directory_ / (session.session_id() + kExtension + ".tmp");
  const int fd = ::open(temp_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) return core::make_error(core::ErrorCode::kIo, "cannot create a state file");
  const bool written = write_all(fd, bytes) && ::fsync(fd) == 0;
  const bool closed = ::close(fd) == 0;
  if (!written || !closed) {
    ::unlink(temp_path.c_str());
    return core::make_error(core::ErrorCode::kIo, "cannot write a state file");
  }
  if (::rename(temp_path.c_str(), final_path.c_str()) != 0) {
    ::unlink(temp_path.c_str());
    return core::make_error(core::ErrorCode::kIo, "cannot replace a state file");
  }
  // The rename itself must reach the disk too.
  const int dir_fd = ::open(directory_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
  return {};
}

std::vector<fluocast::v1::SavedSession> SessionStore::load_all(std::vector<std::string>* skipped) const {
  std::vector<fluocast::v1::SavedSession> sessions;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(directory_, ec)) {
    const std::string name = entry.path().filename().string();
    if (!name.ends_with(kExtension) || !entry.is_regular_file(ec)) continue;  // *.tmp leftovers are ignored
    std::ifstream in(entry.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    fluocast::v1::SavedSession session;
    const std::string expected_id = name.substr(0, name.size() - std::string(kExtension).size());
    if (!in.good() && !in.eof()) {
      if (skipped) skipped->push_back(name);
      continue;
    }
    if (!session.ParseFromString(bytes) || session.session_id() != expected_id ||
        !is_valid_session_id(session.session_id()) || session.owner_token().empty()) {
      if (skipped) skipped->push_back(name);
      continue;
    }
    sessions.push_back(std::move(session));
  }
  std::sort(sessions.begin(), sessions.end(),
            [](const auto& a, const auto& b) { return a.session_id() < b.session_id(); });
  return sessions;
}

}  // namespace fluocast::session
