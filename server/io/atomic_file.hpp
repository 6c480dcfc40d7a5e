#pragma once
// A file written whole or not at all, for state that is written in pieces (a sparse mask brick by
// brick): bytes go to a hidden temporary sibling of the target (same folder, so the rename is
// atomic); commit() fsyncs it, renames it over the target and fsyncs the folder. Destroying an
// uncommitted writer removes the temporary file, so an error or a crash never leaves a truncated
// file under the target's name and never touches an existing one. Errors name the target by its
// file name only.
#include <cstddef>
#include <filesystem>
#include <span>
#include <string>

#include "core/result.hpp"

namespace fluocast::io {

class AtomicFileWriter {
 public:
  static core::Result<AtomicFileWriter> create(const std::filesystem::path& target);
  AtomicFileWriter(AtomicFileWriter&& other) noexcept;
  AtomicFileWriter& operator=(AtomicFileWriter&&) = delete;
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  ~AtomicFileWriter();

  core::Status write(std::span<const std::byte> bytes);
  std::size_t written() const { return written_; }
  core::Status commit();

 private:
  AtomicFileWriter(std::filesystem::path target, std::filesystem::path temporary, int fd)
      : target_(std::move(target)), temporary_(std::move(temporary)), fd_(fd) {}
  core::Error error(const std::string& what) const;

  std::filesystem::path target_;
  std::filesystem::path temporary_;
  int fd_ = -1;
  std::size_t written_ = 0;
  bool committed_ = false;
};

}  // namespace fluocast::io
