#include "session/mask_store.hpp"

#include <algorithm>
#include <fstream>

#include "io/open_dataset.hpp"
#include "io/tiff_writer.hpp"
#include "segment/sparse_mask.hpp"
#include "segment/sparse_mask_file.hpp"
#include "session/log.hpp"
#include "session/session_store.hpp"

namespace fluocast::session {

namespace fs = std::filesystem;

core::Result<std::unique_ptr<MaskStore>> MaskStore::open(const fs::path& directory) {
  std::error_code ec;
  fs::create_directories(directory, ec);
  if (ec || !fs::is_directory(directory, ec)) {
    return core::make_error(core::ErrorCode::kIo, "cannot create the mask folder in the state directory");
  }
  fs::permissions(directory, fs::perms::owner_all, fs::perm_options::replace, ec);
  // A derived channel still being written when the last server stopped is no channel of anyone
  // (its session never added it): the file and any temporary sibling of it go.
  for (fs::directory_iterator it(directory, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.find(".calc") != std::string::npos &&
        (name.ends_with(".nrrd") || name.find(".nrrd.tmp-") != std::string::npos)) {
      std::error_code ignored;
      fs::remove(it->path(), ignored);
    }
  }
  return std::unique_ptr<MaskStore>(new MaskStore(directory));
}

MaskStore::MaskStore(fs::path directory) : directory_(std::move(directory)) {
  writer_ = std::thread([this] { run(); });
}

MaskStore::~MaskStore() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  writer_.join();
}

fs::path MaskStore::path_for(const std::string& session_id, int channel, Kind kind) const {
  const char* suffix = kind == Kind::kChannel ? ".d" : ".c";
  return directory_ / (session_id + suffix + std::to_string(channel) + (kind == Kind::kSparseMask ? ".fsm" : ".tif"));
}

fs::path MaskStore::calculation_path(const std::string& session_id, std::uint64_t job_id) const {
  return directory_ / (session_id + ".calc" + std::to_string(job_id) + ".nrrd");
}

void MaskStore::save_streamed_channel(const std::string& session_id, int channel,
                                      std::shared_ptr<DerivedChannelFile> file, std::string name) {
  if (!is_valid_session_id(session_id) || channel < 0 || !file) return;
  {
    std::lock_guard lock(mutex_);
    // A pending save this one replaces drops its file (removed unless another owner keeps it).
    pending_[{session_id, channel, Kind::kChannel}] = Pending{nullptr, std::move(name), std::move(file)};
  }
  wake_.notify_all();
}

void MaskStore::save(const std::string& session_id, int channel, std::shared_ptr<const core::Volume> mask) {
  if (!is_valid_session_id(session_id) || channel < 0) return;
  {
    std::lock_guard lock(mutex_);
    pending_[{session_id, channel, Kind::kMask}] = Pending{std::move(mask), {}};
  }
  wake_.notify_all();
}

void MaskStore::save_channel(const std::string& session_id, int channel, std::shared_ptr<const core::Volume> volume,
                             std::string name) {
  if (!is_valid_session_id(session_id) || channel < 0) return;
  {
    std::lock_guard lock(mutex_);
    pending_[{session_id, channel, Kind::kChannel}] = Pending{std::move(volume), std::move(name)};
  }
  wake_.notify_all();
}

core::Result<MaskStore::StoredChannel> MaskStore::load_channel(const std::string& session_id, int channel,
                                                               glm::ivec3 dims) const {
  if (!is_valid_session_id(session_id) || channel < 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "bad session id");
  }
  const fs::path path = path_for(session_id, channel, Kind::kChannel);
  const fs::path streamed_path = fs::path(path).replace_extension(".nrrd");
  std::error_code ec;
  const auto read_name = [&](std::string& name) {
    std::ifstream in(fs::path(path).replace_extension(".name"), std::ios::binary);
    std::getline(in, name, '\0');
    if (name.size() > 128) name.resize(128);  // names are limited when made, too
    if (name.empty()) name = "channel " + std::to_string(channel);
  };
  // Each save removes the other form after writing its own; should a crash leave both, the newer wins.
  const bool dense = fs::exists(path, ec);
  if (fs::exists(streamed_path, ec) &&
      (!dense || fs::last_write_time(streamed_path, ec) >= fs::last_write_time(path, ec))) {
    StoredChannel out;
    out.streamed_file = streamed_path;
    read_name(out.name);
    return out;
  }
  if (!dense) return core::make_error(core::ErrorCode::kNotFound, "no stored channel");
  auto dataset = io::open_dataset(path.string());
  if (!dataset) return dataset.error();
  auto tp = (*dataset)->timepoint(0);
  if (!tp) return tp.error();
  if ((*tp)->channels.size() != 1) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "stored channel is not one channel");
  }
  const core::Volume& v = *(*tp)->channels.front();
  if (v.dims() != dims) return core::make_error(core::ErrorCode::kInvalidArgument, "stored channel does not match the dataset");
  StoredChannel out{core::Volume(v.dims(), v.type(), v.spacing_um()), {}};
  std::copy(v.bytes().begin(), v.bytes().end(), out.volume.bytes().begin());
  out.volume.compute_range();
  read_name(out.name);
  return out;
}

core::Result<core::Volume> MaskStore::load(const std::string& session_id, int channel, glm::ivec3 dims,
                                           std::size_t max_sparse_bytes) const {
  if (!is_valid_session_id(session_id) || channel < 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "bad session id");
  }
  const fs::path path = path_for(session_id, channel);
  const fs::path sparse_path = path_for(session_id, channel, Kind::kSparseMask);
  std::error_code ec;
  const bool dense = fs::exists(path, ec);
  const bool sparse = fs::exists(sparse_path, ec);
  if (!dense && !sparse) return core::make_error(core::ErrorCode::kNotFound, "no stored mask");
  // Each save removes the other form after writing its own; should a crash leave both, the newer wins.
  if (sparse && (!dense || fs::last_write_time(sparse_path, ec) >= fs::last_write_time(path, ec))) {
    auto mask = segment::read_sparse_mask(sparse_path, dims, max_sparse_bytes);
    if (!mask) return mask.error();
    return *segment::sparse_mask_volume(std::move(*mask));
  }
  auto dataset = io::open_dataset(path.string());
  if (!dataset) return dataset.error();
  auto tp = (*dataset)->timepoint(0);
  if (!tp) return tp.error();
  if ((*tp)->channels.size() != 1) return core::make_error(core::ErrorCode::kInvalidArgument, "stored mask is not one channel");
  const core::Volume& v = *(*tp)->channels.front();
  if (v.type() != core::DataType::kU8 || v.dims() != dims) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "stored mask does not match the dataset");
  }
  core::Volume copy(v.dims(), core::DataType::kU8, v.spacing_um());
  std::copy(v.bytes().begin(), v.bytes().end(), copy.bytes().begin());
  return copy;
}

void MaskStore::flush() {
  std::unique_lock lock(mutex_);
  idle_.wait(lock, [this] { return pending_.empty() && !writing_; });
}

std::uint64_t MaskStore::writes() const {
  std::lock_guard lock(mutex_);
  return writes_;
}

void MaskStore::write(const Key& key, const Pending& item) {
  const auto& [session_id, channel, kind] = key;
  const fs::path path = path_for(session_id, channel, kind);
  const auto& volume = item.volume;
  const segment::SparseMask* sparse = volume ? segment::sparse_mask_of(*volume) : nullptr;
  // An all-zero mask is no selection; an all-zero derived channel is still a channel.
  const bool remove =
      (!volume && !item.file) || (sparse != nullptr && sparse->allocated_bricks() == 0) ||
      (kind == Kind::kMask && sparse == nullptr &&
       std::all_of(volume->bytes().begin(), volume->bytes().end(), [](std::byte b) { return b == std::byte{0}; }));
  core::Status status;
  std::error_code ec;
  if (remove) {
    fs::remove(path, ec);
    if (kind == Kind::kMask) fs::remove(path_for(session_id, channel, Kind::kSparseMask), ec);
    if (kind == Kind::kChannel) {
      fs::remove(fs::path(path).replace_extension(".name"), ec);
      fs::remove(fs::path(path).replace_extension(".nrrd"), ec);
    }
  } else if (kind == Kind::kMask) {
    // A selection is kept in one form: the new one is written, then the other removed.
    const fs::path sparse_path = path_for(session_id, channel, Kind::kSparseMask);
    status = sparse != nullptr ? segment::write_sparse_mask(sparse_path, *sparse) : io::write_tiff(path, *volume);
    if (status) fs::remove(sparse != nullptr ? path : sparse_path, ec);
  } else {
    // The name first (temporary file, then rename), so a stored volume always has its name.
    const fs::path name_path = fs::path(path).replace_extension(".name");
    const fs::path temporary = fs::path(name_path).concat(".tmp");
    {
      std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
      out << item.name;
      if (!out) status = core::make_error(core::ErrorCode::kIo, "cannot write the channel name");
    }
    if (status) fs::rename(temporary, name_path, ec);
    if (status && ec) status = core::make_error(core::ErrorCode::kIo, "cannot write the channel name");
    const fs::path streamed_path = fs::path(path).replace_extension(".nrrd");
    if (status && item.file) {
      // The finished calculation file becomes the stored copy (same folder: an atomic rename).
      item.file->keep();
      fs::rename(item.file->path(), streamed_path, ec);
      if (ec) status = core::make_error(core::ErrorCode::kIo, "cannot keep the derived channel's file");
      if (status) fs::remove(path, ec);
    } else if (status) {
      status = io::write_tiff(path, *volume);
      if (status) fs::remove(streamed_path, ec);
    }
  }
  if (!status) {
    log(LogLevel::kError, "session", kind == Kind::kMask ? "saving a mask failed" : "saving a derived channel failed",
        {{"session", session_id}, {"detail", status.error().message}});
  }
}

void MaskStore::run() {
  std::unique_lock lock(mutex_);
  while (true) {
    wake_.wait(lock, [this] { return stopping_ || !pending_.empty(); });
    if (pending_.empty()) {
      if (stopping_) return;
      continue;
    }
    auto node = pending_.extract(pending_.begin());
    writing_ = true;
    lock.unlock();
    write(node.key(), node.mapped());
    lock.lock();
    writing_ = false;
    ++writes_;
    if (pending_.empty()) idle_.notify_all();
  }
}

}  // namespace fluocast::session
