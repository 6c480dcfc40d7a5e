#include "io/inflate_cache.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <vector>

#include "io/text_utils.hpp"

namespace fluocast::io {
namespace fs = std::filesystem;

namespace {

struct Copy {
  fs::path path;
  std::uint64_t bytes = 0;
  fs::file_time_type used;
};

// Removes `copy` unless an open dataset holds it: the exclusive lock is taken without waiting and
// kept across the unlink, so a reader that opens the copy meanwhile finds it gone, never half-removed.
bool remove_unless_held(const fs::path& copy) {
  const int fd = ::open(copy.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return errno == ENOENT;  // already gone: its room is free
  bool removed = false;
  if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
    std::error_code ec;
    removed = fs::remove(copy, ec) && !ec;
  }
  ::close(fd);
  return removed;
}

}  // namespace

core::Result<CopyRoom> make_room_for_copy(const fs::path& folder, std::uint64_t bytes, std::uint64_t cap_bytes,
                                          const std::string& what) {
  CopyRoom room;
  if (cap_bytes == 0) return room;
  if (bytes > cap_bytes) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            what + " (" + mib_text(bytes) + ") is larger than the NRRD cache's cap (" + mib_text(cap_bytes) +
                                "); raise --nrrd-cache-mb, or convert the file to raw NRRD or OME-Zarr to stream it");
  }
  std::vector<Copy> copies;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.starts_with('.') || !name.ends_with(kInflatedCopySuffix)) continue;
    std::error_code entry_ec;
    if (!it->is_regular_file(entry_ec)) continue;
    Copy copy{it->path(), it->file_size(entry_ec), it->last_write_time(entry_ec)};
    if (!entry_ec) copies.push_back(std::move(copy));
  }
  for (const Copy& c : copies) room.kept_bytes += c.bytes;
  std::sort(copies.begin(), copies.end(), [](const Copy& a, const Copy& b) { return a.used < b.used; });
  for (const Copy& c : copies) {
    if (room.kept_bytes + bytes <= cap_bytes) break;
    if (!remove_unless_held(c.path)) continue;
    room.kept_bytes -= c.bytes;
    room.removed_bytes += c.bytes;
    ++room.removed_files;
  }
  if (room.kept_bytes + bytes > cap_bytes) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "the NRRD cache's cap (" + mib_text(cap_bytes) + ") has no room for " + what + " (" +
                                mib_text(bytes) + "): " + mib_text(room.kept_bytes) +
                                " of copies are held by open datasets; close some, or raise --nrrd-cache-mb");
  }
  return room;
}

core::Result<int> open_held_copy(const fs::path& copy) {
  const int fd = ::open(copy.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return core::make_error(errno == ENOENT ? core::ErrorCode::kNotFound : core::ErrorCode::kIo,
                            "the inflated copy cannot be opened");
  }
  int locked = 0;
  while ((locked = ::flock(fd, LOCK_SH)) != 0 && errno == EINTR) {
  }
  // Only a remover holds the exclusive lock, and only across its unlink: if the copy went
  // meanwhile, this descriptor names a removed file.
  std::error_code ec;
  if (locked != 0 || !fs::exists(copy, ec)) {
    ::close(fd);
    return core::make_error(core::ErrorCode::kNotFound, "the inflated copy was removed while being opened");
  }
  fs::last_write_time(copy, fs::file_time_type::clock::now(), ec);  // recency; a read-only folder keeps the old one
  return fd;
}

}  // namespace fluocast::io
