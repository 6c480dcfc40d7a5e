#include "session/download_store.hpp"

#include <stdlib.h>
#include <unistd.h>

#include <system_error>
#include <vector>

#include "session/tokens.hpp"

namespace fluocast::session {

namespace {
void remove_quietly(const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::remove(path, ec);
}
}  // namespace

core::Result<std::unique_ptr<DownloadStore>> DownloadStore::create(DownloadStoreOptions options) {
  std::error_code ec;
  std::filesystem::path parent = options.parent.empty() ? std::filesystem::temp_directory_path(ec) : options.parent;
  if (ec) return core::make_error(core::ErrorCode::kIo, "no temporary folder for downloads");
  std::string pattern = (parent / "fluocast-downloads-XXXXXX").string();
  if (::mkdtemp(pattern.data()) == nullptr) return core::make_error(core::ErrorCode::kIo, "cannot create the downloads folder");
  return std::unique_ptr<DownloadStore>(new DownloadStore(std::move(options), std::filesystem::path(pattern)));
}

DownloadStore::DownloadStore(DownloadStoreOptions options, std::filesystem::path folder)
    : options_(std::move(options)), folder_(std::move(folder)) {}

DownloadStore::~DownloadStore() {
  std::error_code ec;
  std::filesystem::remove_all(folder_, ec);
}

std::filesystem::path DownloadStore::scratch_path(std::string_view extension) {
  std::uint64_t n;
  {
    std::lock_guard lock(mutex_);
    n = ++counter_;
  }
  return folder_ / ("part-" + std::to_string(::getpid()) + "-" + std::to_string(n) + "." + std::string(extension));
}

core::Result<std::string> DownloadStore::publish(const std::filesystem::path& file, std::string file_name,
                                                 std::string content_type) {
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(file, ec);
  if (ec) return core::make_error(core::ErrorCode::kIo, "the download file is missing");
  auto token = random_token();
  if (!token) {
    remove_quietly(file);
    return token.error();
  }
  std::vector<std::filesystem::path> evicted;
  {
    std::lock_guard lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    sweep_locked(now);
    // Over a bound: drop the oldest downloads (never the new one).
    while (!entries_.empty() && (entries_.size() + 1 > options_.max_files || total_bytes_ + bytes > options_.max_bytes)) {
      auto oldest = entries_.begin();
      for (auto it = entries_.begin(); it != entries_.end(); ++it) {
        if (it->second.order < oldest->second.order) oldest = it;
      }
      total_bytes_ -= oldest->second.download.bytes;
      evicted.push_back(oldest->second.download.path);
      entries_.erase(oldest);
    }
    if (bytes > options_.max_bytes) {
      evicted.push_back(file);
    } else {
      Entry entry{Download{file, std::move(file_name), std::move(content_type), bytes}, now + options_.ttl, ++counter_};
      entries_.emplace(*token, std::move(entry));
      total_bytes_ += bytes;
    }
  }
  for (const auto& path : evicted) remove_quietly(path);
  if (bytes > options_.max_bytes) return core::make_error(core::ErrorCode::kResourceExhausted, "the download is too large");
  return *token;
}

void DownloadStore::sweep_locked(std::chrono::steady_clock::time_point now) {
  for (auto it = entries_.begin(); it != entries_.end();) {
    if (it->second.expires <= now) {
      total_bytes_ -= it->second.download.bytes;
      remove_quietly(it->second.download.path);  // cheap unlink; rare
      it = entries_.erase(it);
    } else {
      ++it;
    }
  }
}

std::optional<Download> DownloadStore::take(std::string_view token) {
  std::lock_guard lock(mutex_);
  sweep_locked(std::chrono::steady_clock::now());
  auto it = entries_.find(token);
  if (it == entries_.end()) return std::nullopt;
  Download d = std::move(it->second.download);
  total_bytes_ -= d.bytes;
  entries_.erase(it);
  return d;
}

void DownloadStore::discard(std::string_view token) {
  if (auto d = take(token)) remove_quietly(d->path);
}

std::size_t DownloadStore::size() const {
  std::lock_guard lock(mutex_);
  return entries_.size();
}

}  // namespace fluocast::session
