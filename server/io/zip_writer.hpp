#pragma once
// A minimal zip archive writer (PKWARE APPNOTE 6.3, no zip64): stored or deflated entries with
// CRC-32 from zlib, written to a file as they come, the central directory at finish(). Used for
// movie exports when no video encoder is available. Limits: 65535 entries and 4 GiB in total;
// exceeding them is an error, never a corrupt archive.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.hpp"

namespace fluocast::io {

enum class ZipMethod : std::uint8_t { kStored, kDeflate };

class ZipWriter {
 public:
  // Creates (truncates) `path`.
  static core::Result<ZipWriter> create(const std::filesystem::path& path);
  ZipWriter(ZipWriter&&) noexcept = default;
  ZipWriter& operator=(ZipWriter&&) noexcept = default;
  ~ZipWriter() = default;  // closes the file; an unfinished archive is not a valid zip

  // `name`: a relative path with '/' separators (no "..", no leading '/'), UTF-8.
  core::Status add(std::string_view name, std::span<const std::uint8_t> data, ZipMethod method = ZipMethod::kStored);
  // Writes the central directory and closes the file.
  core::Status finish();

  std::size_t entries() const { return entries_.size(); }
  std::uint64_t bytes_written() const { return offset_; }

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  struct Entry {
    std::string name;
    std::uint32_t crc = 0;
    std::uint32_t compressed = 0;
    std::uint32_t size = 0;
    std::uint32_t offset = 0;
    std::uint16_t method = 0;
  };
  ZipWriter(std::unique_ptr<std::FILE, FileCloser> file, std::filesystem::path path);
  core::Status write(std::span<const std::uint8_t> bytes);

  std::unique_ptr<std::FILE, FileCloser> file_;
  std::filesystem::path path_;
  std::vector<Entry> entries_;
  std::uint64_t offset_ = 0;
  std::uint16_t dos_time_ = 0;
  std::uint16_t dos_date_ = 0;
  bool finished_ = false;
};

}  // namespace fluocast::io
