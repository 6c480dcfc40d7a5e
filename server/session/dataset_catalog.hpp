#pragma once
// The datasets a server may show (`serve --data-root DIR`, repeatable): lists them with their
// metadata and opens them through the process-wide io::DatasetStore (one copy per canonical
// path, shared by every session). Clients only ever see root-relative paths.
//
// Threads: list() and open() block on disk, so sessions and the HTTP API use the *_async forms,
// which run on the catalog's own bounded pools and call `done` there (callers post back to their
// strand). Listing and opening share one thread; timepoint reads for playback use another pool,
// so a slow listing never delays a frame. A full queue refuses work (the caller reports it).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "fluocast/v1/fluocast.pb.h"
#include "io/data_roots.hpp"
#include "io/dataset_store.hpp"
#include "session/session.hpp"

namespace fluocast::io {
class IoThreadPool;
class ReadProgress;
}

namespace fluocast::session {

struct CatalogEntry {
  std::string path;  // root-relative, '/' separators
  bool folder = false;
  std::optional<core::DatasetInfo> info;
  std::string error;  // why the metadata could not be read (names the file only)
};

struct CatalogListing {
  std::vector<CatalogEntry> entries;
  bool truncated = false;  // more datasets exist than max_entries
};

struct CatalogOptions {
  std::vector<std::filesystem::path> roots;
  io::StoreOptions store;
  std::size_t max_entries = 500;
  int max_depth = 4;
  std::size_t max_queued = 16;  // per pool
  int read_threads = 2;
};

class DatasetCatalog {
 public:
  // Every root must be an existing directory.
  static core::Result<std::unique_ptr<DatasetCatalog>> create(CatalogOptions options);
  ~DatasetCatalog();
  DatasetCatalog(const DatasetCatalog&) = delete;
  DatasetCatalog& operator=(const DatasetCatalog&) = delete;

  // Blocking forms (start-up, tests, and the catalog's own threads).
  CatalogListing list();
  // `relative` resolved under the roots (no "..", absolute paths or escaping symlinks); the
  // result's timepoint 0 is loaded and its name is the normalized relative path.
  // `progress` (optional) counts the read and may cancel it (ErrorCode::kCancelled).
  core::Result<SessionDataset> open(std::string_view relative, io::ReadProgress* progress = nullptr);

  // Non-blocking; false when the queue is full (then `done` is never called).
  bool list_async(std::function<void(CatalogListing)> done);
  bool open_async(std::string relative, std::function<void(core::Result<SessionDataset>)> done,
                  std::shared_ptr<io::ReadProgress> progress = nullptr);
  // Reads timepoint t through the store (joins a prefetch already in flight).
  bool read_async(std::shared_ptr<io::StoredDataset> dataset, int t,
                  std::function<void(core::Result<std::shared_ptr<const core::Timepoint>>)> done);

  io::DatasetStore& store() { return *store_; }

 private:
  DatasetCatalog(CatalogOptions options, io::DataRoots roots);
  core::Result<core::DatasetInfo> metadata(const std::filesystem::path& path);

  struct CachedInfo {
    std::filesystem::file_time_type modified;
    std::uintmax_t size = 0;
    core::Result<core::DatasetInfo> info;
  };

  const CatalogOptions options_;
  const io::DataRoots roots_;
  std::unique_ptr<io::DatasetStore> store_;
  std::mutex info_mutex_;
  std::map<std::string, CachedInfo> info_cache_;  // canonical path -> metadata, bounded
  // Joined first in the destructor, while everything their tasks touch is still alive.
  std::unique_ptr<io::IoThreadPool> control_pool_;
  std::unique_ptr<io::IoThreadPool> read_pool_;
};

// GET /api/datasets body: {"datasets":[{path, folder, name, format, dims{x,y,z,c,t}, channels,
// timepoints, dtype, significant_bits, voxel_size_um{x,y,z,from_file}} or {path, folder, error}],
// "truncated":bool}.
std::string listing_to_json(const CatalogListing& listing);
void listing_to_proto(const CatalogListing& listing, fluocast::v1::DatasetList* out);

}  // namespace fluocast::session
