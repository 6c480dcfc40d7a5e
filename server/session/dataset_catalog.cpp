#include "session/dataset_catalog.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <system_error>

#include "io/io_thread_pool.hpp"
#include "session/scene_codec.hpp"
#include "core/json_text.hpp"

namespace fluocast::session {

namespace fs = std::filesystem;

namespace {


std::string json_number(double value) {
  if (!std::isfinite(value)) return "0";
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  return ec == std::errc() ? std::string(buffer, end) : "0";
}

std::string json_bool(bool value) { return value ? "true" : "false"; }

bool lies_under(const fs::path& root, const fs::path& path) {
  const auto [root_end, path_it] = std::mismatch(root.begin(), root.end(), path.begin(), path.end());
  return root_end == root.end();
}

}  // namespace

core::Result<std::unique_ptr<DatasetCatalog>> DatasetCatalog::create(CatalogOptions options) {
  auto roots = io::DataRoots::create(options.roots);
  if (!roots) return roots.error();
  return std::unique_ptr<DatasetCatalog>(new DatasetCatalog(std::move(options), std::move(*roots)));
}

DatasetCatalog::DatasetCatalog(CatalogOptions options, io::DataRoots roots)
    : options_(std::move(options)),
      roots_(std::move(roots)),
      store_(std::make_unique<io::DatasetStore>(options_.store)),
      control_pool_(std::make_unique<io::IoThreadPool>(1, options_.max_queued)),
      read_pool_(std::make_unique<io::IoThreadPool>(std::max(1, options_.read_threads), options_.max_queued)) {}

DatasetCatalog::~DatasetCatalog() {
  // Join the pools before the store and the caches they use go away.
  read_pool_.reset();
  control_pool_.reset();
}

core::Result<core::DatasetInfo> DatasetCatalog::metadata(const fs::path& path) {
  std::error_code ec;
  const auto modified = fs::last_write_time(path, ec);
  const std::uintmax_t size = fs::is_regular_file(path, ec) ? fs::file_size(path, ec) : 0;
  const std::string key = path.string();
  {
    std::lock_guard lock(info_mutex_);
    if (auto it = info_cache_.find(key); it != info_cache_.end() && it->second.modified == modified &&
                                         it->second.size == size) {
      return it->second.info;
    }
  }
  io::OpenOptions open = options_.store.open;
  open.read_first_timepoint = false;  // metadata only: a listing must not read voxels
  auto dataset = io::open_dataset(key, open);
  core::Result<core::DatasetInfo> info = dataset ? core::Result<core::DatasetInfo>((*dataset)->info())
                                                 : core::Result<core::DatasetInfo>(dataset.error());
  std::lock_guard lock(info_mutex_);
  if (info_cache_.size() >= 4 * options_.max_entries) info_cache_.clear();  // bounded; rebuilt on demand
  info_cache_.insert_or_assign(key, CachedInfo{modified, size, info});
  return info;
}

CatalogListing DatasetCatalog::list() {
  CatalogListing listing;
  auto found = roots_.list(options_.max_entries + 1, options_.max_depth);
  if (found.size() > options_.max_entries) {
    found.resize(options_.max_entries);
    listing.truncated = true;
  }
  for (const auto& item : found) {
    // With several roots a relative path names the first root that holds it: list that one only.
    auto resolved = roots_.resolve(item.relative_path);
    if (!resolved) continue;
    if (!lies_under(roots_.roots()[static_cast<std::size_t>(item.root)], *resolved)) continue;
    CatalogEntry entry;
    entry.path = item.relative_path;
    entry.folder = item.folder;
    auto info = metadata(*resolved);
    if (info) {
      entry.info = std::move(*info);
    } else {
      entry.error = info.error().message;
    }
    listing.entries.push_back(std::move(entry));
  }
  return listing;
}

core::Result<SessionDataset> DatasetCatalog::open(std::string_view relative, io::ReadProgress* progress) {
  auto resolved = roots_.resolve(relative);
  if (!resolved) return resolved.error();
  auto stored = store_->open(resolved->string(), progress);
  if (!stored) return stored.error();
  auto first = (*stored)->timepoint(0);
  if (!first) return first.error();
  SessionDataset out;
  out.dataset = (*stored)->dataset();
  out.name = fs::path(std::string(relative)).lexically_normal().generic_string();
  while (out.name.size() > 1 && out.name.back() == '/') out.name.pop_back();
  out.timepoint = std::move(*first);
  out.stored = std::move(*stored);
  return out;
}

bool DatasetCatalog::list_async(std::function<void(CatalogListing)> done) {
  return control_pool_->try_post([this, done = std::move(done)] { done(list()); });
}

bool DatasetCatalog::open_async(std::string relative, std::function<void(core::Result<SessionDataset>)> done,
                                std::shared_ptr<io::ReadProgress> progress) {
  return control_pool_->try_post([this, relative = std::move(relative), done = std::move(done),
                                  progress = std::move(progress)] { done(open(relative, progress.get())); });
}

bool DatasetCatalog::read_async(std::shared_ptr<io::StoredDataset> dataset, int t,
                                std::function<void(core::Result<std::shared_ptr<const core::Timepoint>>)> done) {
  return read_pool_->try_post(
      [dataset = std::move(dataset), t, done = std::move(done)] { done(dataset->timepoint(t)); });
}

std::string listing_to_json(const CatalogListing& listing) {
  std::string out = "{\"datasets\":[";
  bool first = true;
  for (const auto& e : listing.entries) {
    if (!first) out += ',';
    first = false;
    out += "{\"path\":" + core::json_quote(e.path) + ",\"folder\":" + json_bool(e.folder);
    if (e.info) {
      const auto& i = *e.info;
      out += ",\"name\":" + core::json_quote(i.name) + ",\"format\":" + core::json_quote(i.format);
      out += ",\"dims\":{\"x\":" + std::to_string(i.dims.x) + ",\"y\":" + std::to_string(i.dims.y) +
             ",\"z\":" + std::to_string(i.dims.z) + ",\"c\":" + std::to_string(i.channel_count) +
             ",\"t\":" + std::to_string(i.timepoint_count) + "}";
      out += ",\"channels\":" + std::to_string(i.channel_count);
      out += ",\"timepoints\":" + std::to_string(i.timepoint_count);
      out += ",\"dtype\":" + core::json_quote(core::data_type_name(i.type));
      out += ",\"significant_bits\":" + std::to_string(i.significant_bits);
      out += ",\"voxel_size_um\":{\"x\":" + json_number(i.voxel_size_um.x) + ",\"y\":" +
             json_number(i.voxel_size_um.y) + ",\"z\":" + json_number(i.voxel_size_um.z) +
             ",\"from_file\":" + json_bool(i.voxel_size_from_file) + "}";
    } else {
      out += ",\"error\":" + core::json_quote(e.error);
    }
    out += '}';
  }
  out += "],\"truncated\":" + json_bool(listing.truncated) + "}\n";
  return out;
}

void listing_to_proto(const CatalogListing& listing, fluocast::v1::DatasetList* out) {
  out->clear_entries();
  for (const auto& e : listing.entries) {
    auto* entry = out->add_entries();
    entry->set_path(e.path);
    entry->set_folder(e.folder);
    if (e.info) {
      dataset_info_to_proto(*e.info, entry->mutable_info());
    } else {
      entry->set_error(e.error);
    }
  }
  out->set_truncated(listing.truncated);
}

}  // namespace fluocast::session
