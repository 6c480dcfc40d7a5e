#pragma once
// Files the browser fetches once with GET /api/downloads/TOKEN (stills, movies): each file lives
// in the store's private temporary folder under a random 128-bit token, is handed out exactly
// once (take() removes it) and is deleted when taken and served, when it expires, when the store
// is over its bounds (oldest first) or when the store is destroyed. Thread-safe.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>

#include "core/result.hpp"

namespace fluocast::session {

struct DownloadStoreOptions {
  std::filesystem::path parent;  // empty = the system temporary folder
  std::chrono::seconds ttl{600};
  std::size_t max_files = 64;
  std::uint64_t max_bytes = 8ull << 30;
};

struct Download {
  std::filesystem::path path;  // owned by the taker now: delete it after serving
  std::string file_name;       // shown to the user (Content-Disposition)
  std::string content_type;
  std::uint64_t bytes = 0;
};

class DownloadStore {
 public:
  static core::Result<std::unique_ptr<DownloadStore>> create(DownloadStoreOptions options = {});
  ~DownloadStore();
  DownloadStore(const DownloadStore&) = delete;
  DownloadStore& operator=(const DownloadStore&) = delete;

  // A fresh path inside the store's folder for a file about to be written (not yet registered).
  std::filesystem::path scratch_path(std::string_view extension);
  // Registers a finished file (moved under the store's control) and returns its one-time token.
  core::Result<std::string> publish(const std::filesystem::path& file, std::string file_name, std::string content_type);
  // The download for `token`, removed from the store, or nothing (unknown, taken or expired).
  std::optional<Download> take(std::string_view token);
  // Deletes a published file that nobody will fetch (its client left).
  void discard(std::string_view token);

  std::size_t size() const;
  const std::filesystem::path& folder() const { return folder_; }

 private:
  struct Entry {
    Download download;
    std::chrono::steady_clock::time_point expires;
    std::uint64_t order = 0;
  };
  DownloadStore(DownloadStoreOptions options, std::filesystem::path folder);
  void sweep_locked(std::chrono::steady_clock::time_point now);

  const DownloadStoreOptions options_;
  const std::filesystem::path folder_;
  mutable std::mutex mutex_;
  std::map<std::string, Entry, std::less<>> entries_;
  std::uint64_t total_bytes_ = 0;
  std::uint64_t counter_ = 0;
};

}  // namespace fluocast::session
