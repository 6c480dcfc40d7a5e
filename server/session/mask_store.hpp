#pragma once
// Persistence of selection masks in the state directory (--state-dir/masks): one Deflate-compressed
// 8-bit TIFF per session and channel (`<session>.c<k>.tif`, io::write_tiff: written to a temporary
// file, fsynced and renamed, so a crash leaves the old or the new mask, never a torn one). Saves go
// to one writer thread, latest wins per file, so no io or render thread waits for the disk; an
// empty mask removes the file.
// The selection of a channel streamed from disk (a sparse mask, segment/sparse_mask.hpp) is kept
// as `<session>.c<k>.fsm` (segment/sparse_mask_file.hpp: only its painted bricks, one brick in
// memory at a time while writing or reading); a save of either form removes the other file.
// Derived channels (channel calculations, extract/delete selection; issue #6) are kept the same
// way as `<session>.d<k>.tif` (k = the channel's index in the session's timepoint, any data type)
// with their display name in `<session>.d<k>.name`, so a restart brings them back. A derived
// channel of streamed channels is never held whole: its job writes it as a raw NRRD
// (`<session>.calc<job>.nrrd`, calculation_path), which becomes `<session>.d<k>.nrrd` once the
// channel is added, and is opened streamed again on restart.
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <tuple>
#include <utility>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "session/derived_channel.hpp"

namespace fluocast::session {

class MaskStore {
 public:
  // Creates the directory (mode 0700) when missing.
  static core::Result<std::unique_ptr<MaskStore>> open(const std::filesystem::path& directory);
  ~MaskStore();  // writes what is still pending, then joins the writer
  MaskStore(const MaskStore&) = delete;
  MaskStore& operator=(const MaskStore&) = delete;

  // Queues the mask of (session, channel); null or all-zero removes the stored one. Thread-safe.
  void save(const std::string& session_id, int channel, std::shared_ptr<const core::Volume> mask);
  // The stored mask (u8), kNotFound when there is none, another error when it is unreadable or
  // does not have `dims`. A sparse one comes back as a streamed volume over its SparseMask
  // (segment::sparse_mask_of); one of more than `max_sparse_bytes` is refused (kResourceExhausted).
  core::Result<core::Volume> load(const std::string& session_id, int channel, glm::ivec3 dims,
                                  std::size_t max_sparse_bytes = std::size_t{256} << 20) const;
  // Queues derived channel `channel` of the session; null removes the stored one. Thread-safe.
  void save_channel(const std::string& session_id, int channel, std::shared_ptr<const core::Volume> volume,
                    std::string name);
  // Where the job `job_id` of a session writes a derived channel of streamed channels (open
  // removes such files a crash left behind).
  std::filesystem::path calculation_path(const std::string& session_id, std::uint64_t job_id) const;
  // Queues derived channel `channel` of the session as the raw NRRD `file` (written at a
  // calculation_path), kept as `<session>.d<k>.nrrd`. Thread-safe.
  void save_streamed_channel(const std::string& session_id, int channel, std::shared_ptr<DerivedChannelFile> file,
                             std::string name);
  struct StoredChannel {
    core::Volume volume;
    std::string name;
    // Set instead of `volume` for a stored streamed channel (open_streamed_derived_channel opens it).
    std::filesystem::path streamed_file;
  };
  // The stored derived channel, kNotFound when there is none, another error when it is unreadable
  // or does not have `dims`.
  core::Result<StoredChannel> load_channel(const std::string& session_id, int channel, glm::ivec3 dims) const;
  // Blocks until every queued save is on disk.
  void flush();
  std::uint64_t writes() const;

 private:
  explicit MaskStore(std::filesystem::path directory);
  enum class Kind { kMask, kChannel, kSparseMask };
  struct Pending {
    std::shared_ptr<const core::Volume> volume;
    std::string name;  // derived channels only
    std::shared_ptr<DerivedChannelFile> file;  // a streamed derived channel's raw NRRD
  };
  using Key = std::tuple<std::string, int, Kind>;
  std::filesystem::path path_for(const std::string& session_id, int channel, Kind kind = Kind::kMask) const;
  void write(const Key& key, const Pending& item);
  void run();

  const std::filesystem::path directory_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable idle_;
  std::map<Key, Pending> pending_;
  bool writing_ = false;
  bool stopping_ = false;
  std::uint64_t writes_ = 0;
  std::thread writer_;
};

}  // namespace fluocast::session
