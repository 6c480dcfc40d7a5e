#pragma once
// A read-only OLE2 compound file (Microsoft "Compound File Binary", used by Olympus OIB): the
// header, FAT, mini FAT and directory are read and checked at open; stream contents are read on
// request, each call with its own file handle so streams can be read from several threads.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.hpp"
#include "io/tiff_file.hpp"

namespace fluocast::io {

class OleFile {
 public:
  // max_stream_bytes caps any stream read later; sizes and chains are validated against the file.
  static core::Result<OleFile> open(const std::filesystem::path& path, std::size_t max_stream_bytes);

  // Streams by full path ("Storage00001/Stream00001"), with their sizes.
  const std::map<std::string, std::uint64_t, std::less<>>& streams() const { return stream_sizes_; }
  core::Result<SharedBytes> read_stream(std::string_view name) const;

 private:
  struct Entry {
    std::uint32_t start = 0;
    std::uint64_t size = 0;
  };
  core::Result<std::vector<std::uint32_t>> chain(const std::vector<std::uint32_t>& table, std::uint32_t start,
                                                 std::uint64_t max_links) const;
  core::Error error(const std::string& what) const;

  std::filesystem::path path_;
  std::string name_;
  std::uint64_t file_size_ = 0;
  std::uint32_t sector_shift_ = 9;
  std::uint32_t mini_shift_ = 6;
  std::uint32_t mini_cutoff_ = 4096;
  std::size_t max_stream_bytes_ = 0;
  std::vector<std::uint32_t> fat_;
  std::vector<std::uint32_t> mini_fat_;
  std::vector<std::uint32_t> mini_stream_sectors_;  // the root entry's chain
  std::map<std::string, Entry, std::less<>> entries_;
  std::map<std::string, std::uint64_t, std::less<>> stream_sizes_;
};

bool has_ole_signature(std::span<const std::byte> head);

}  // namespace fluocast::io
