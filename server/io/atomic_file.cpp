#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

std::string name_of(const fs::path& path) {
  const std::string name = path.filename().string();
  return name.empty() ? std::string("output") : name;
}

}  // namespace

core::Result<AtomicFileWriter> AtomicFileWriter::create(const fs::path& target) {
  if (target.empty() || target.filename().empty()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the output path must name a file");
  }
  std::error_code ec;
  if (fs::is_directory(target, ec)) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            "cannot write " + name_of(target) + ": a folder of that name exists");
  }
  static std::atomic<unsigned> counter{0};
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  fs::path temporary = folder / ("." + target.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                                 std::to_string(counter.fetch_add(1)));
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    const int e = errno;
    const core::ErrorCode code = e == ENOENT || e == ENOTDIR   ? core::ErrorCode::kNotFound
                                 : e == EACCES || e == EROFS ? core::ErrorCode::kPermissionDenied
                                                             : core::ErrorCode::kIo;
    return core::make_error(code, "cannot write " + name_of(target) + ": cannot create it (" + std::strerror(e) + ")");
  }
  return AtomicFileWriter(target, std::move(temporary), fd);
}

AtomicFileWriter::AtomicFileWriter(AtomicFileWriter&& other) noexcept
    : target_(std::move(other.target_)),
      temporary_(std::move(other.temporary_)),
      fd_(other.fd_),
      written_(other.written_),
      committed_(other.committed_) {
  other.fd_ = -1;
  other.committed_ = true;  // the moved-from writer owns no temporary file any more
}

AtomicFileWriter::~AtomicFileWriter() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) ::unlink(temporary_.c_str());
}

core::Error AtomicFileWriter::error(const std::string& what) const {
  return core::make_error(core::ErrorCode::kIo, "cannot write " + name_of(target_) + ": " + what);
}

core::Status AtomicFileWriter::write(std::span<const std::byte> bytes) {
  if (fd_ < 0 || committed_) return error("the file is already closed");
  const std::byte* p = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return error(std::strerror(errno));
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  written_ += bytes.size();
  return {};
}

core::Status AtomicFileWriter::commit() {
  if (fd_ < 0 || committed_) return error("the file is already closed");
  if (::fsync(fd_) != 0) return error(std::string("cannot sync (") + std::strerror(errno) + ")");
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) return error(std::string("cannot close (") + std::strerror(errno) + ")");
  if (::rename(temporary_.c_str(), target_.c_str()) != 0) {
    return error(std::string("cannot replace it (") + std::strerror(errno) + ")");
  }
  committed_ = true;
  const fs::path folder = target_.has_parent_path() ? target_.parent_path() : fs::path(".");
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  const bool synced = dir >= 0 && ::fsync(dir) == 0;
  if (dir >= 0) ::close(dir);
  if (!synced) return error("cannot sync the folder");
  return {};
}

}  // namespace fluocast::io
