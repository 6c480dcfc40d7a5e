#include "io/ole_file.hpp"

#include <cstring>
#include <fstream>

namespace fluocast::io {

namespace {

constexpr std::uint32_t kEndOfChain = 0xFFFFFFFE;
constexpr std::uint32_t kNoStream = 0xFFFFFFFF;
constexpr unsigned char kSignature[8] = {0xD0, 0xCF, 0x11, 0xE0, 0xA1, 0xB1, 0x1A, 0xE1};

template <typename T>
T le(const std::byte* p) {
  T v{};
  std::memcpy(&v, p, sizeof v);  // compound files are little-endian like our hosts
  return v;
}

bool read_at(std::ifstream& in, std::uint64_t offset, std::byte* out, std::size_t size) {
  in.seekg(static_cast<std::streamoff>(offset));
  in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(size));
  return static_cast<std::size_t>(in.gcount()) == size;
}

std::string utf16_name(const std::byte* p, std::uint16_t bytes) {
  std::string out;
  for (std::uint16_t i = 0; i + 1 < bytes && i < 64; i += 2) {
    const auto unit = static_cast<std::uint16_t>(le<std::uint16_t>(p + i));
    if (unit == 0) break;
    out += unit < 0x80 ? static_cast<char>(unit) : '?';  // OIB names are ASCII
  }
  return out;
}

}  // namespace

bool has_ole_signature(std::span<const std::byte> head) {
  return head.size() >= 8 && std::memcmp(head.data(), kSignature, 8) == 0;
}

core::Error OleFile::error(const std::string& what) const {
  return core::make_error(core::ErrorCode::kCorruptData, name_ + ": " + what);
}

core::Result<std::vector<std::uint32_t>> OleFile::chain(const std::vector<std::uint32_t>& table, std::uint32_t start,
                                                        std::uint64_t max_links) const {
  std::vector<std::uint32_t> sectors;
  std::uint32_t s = start;
  while (s != kEndOfChain) {
    if (s >= table.size()) return error("a sector chain points outside the allocation table");
    if (sectors.size() >= max_links || sectors.size() >= table.size()) return error("a sector chain loops or is too long");
    sectors.push_back(s);
    s = table[s];
  }
  return sectors;
}

core::Result<OleFile> OleFile::open(const std::filesystem::path& path, std::size_t max_stream_bytes) {
  OleFile ole;
  ole.path_ = path;
  ole.name_ = path.filename().string();
  ole.max_stream_bytes_ = max_stream_bytes;
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::make_error(core::ErrorCode::kNotFound, ole.name_ + ": cannot be opened");
  in.seekg(0, std::ios::end);
  ole.file_size_ = static_cast<std::uint64_t>(in.tellg());
  std::byte header[512];
  if (!read_at(in, 0, header, sizeof header)) return ole.error("truncated compound-file header");
  if (!has_ole_signature({header, 8})) return ole.error("not an OLE2 compound file");
  if (le<std::uint16_t>(header + 0x1C) != 0xFFFE) return ole.error("compound file has a bad byte-order mark");
  ole.sector_shift_ = le<std::uint16_t>(header + 0x1E);
  ole.mini_shift_ = le<std::uint16_t>(header + 0x20);
  if ((ole.sector_shift_ != 9 && ole.sector_shift_ != 12) || ole.mini_shift_ != 6) {
    return ole.error("compound file has an unsupported sector size");
  }
  const std::uint64_t sector_size = std::uint64_t{1} << ole.sector_shift_;
  const std::uint32_t fat_sectors = le<std::uint32_t>(header + 0x2C);
  const std::uint32_t first_dir = le<std::uint32_t>(header + 0x30);
  ole.mini_cutoff_ = le<std::uint32_t>(header + 0x38);
  const std::uint32_t first_mini_fat = le<std::uint32_t>(header + 0x3C);
  const std::uint32_t mini_fat_sectors = le<std::uint32_t>(header + 0x40);
  std::uint32_t difat_next = le<std::uint32_t>(header + 0x44);
  const std::uint32_t difat_sectors = le<std::uint32_t>(header + 0x48);
  const std::uint64_t sectors_in_file = ole.file_size_ > sector_size ? (ole.file_size_ - sector_size) / sector_size + 1 : 0;
  if (fat_sectors == 0 || fat_sectors > sectors_in_file || mini_fat_sectors > sectors_in_file ||
      difat_sectors > sectors_in_file) {
    return ole.error("compound-file header declares more sectors than the file holds (truncated?)");
  }
  auto sector_offset = [&](std::uint32_t s) { return (static_cast<std::uint64_t>(s) + 1) * sector_size; };
  auto read_sector = [&](std::uint32_t s, std::vector<std::byte>& out) {
    out.resize(sector_size);
    return s < sectors_in_file && read_at(in, sector_offset(s), out.data(), out.size());
  };

  // FAT sector numbers: 109 in the header, the rest in the DIFAT chain.
  std::vector<std::uint32_t> fat_list;
  for (int i = 0; i < 109 && fat_list.size() < fat_sectors; ++i) fat_list.push_back(le<std::uint32_t>(header + 0x4C + 4 * i));
  std::vector<std::byte> sector;
  for (std::uint32_t d = 0; d < difat_sectors && fat_list.size() < fat_sectors; ++d) {
    if (!read_sector(difat_next, sector)) return ole.error("unreadable DIFAT sector (truncated?)");
    const std::size_t per = sector_size / 4 - 1;
    for (std::size_t i = 0; i < per && fat_list.size() < fat_sectors; ++i) fat_list.push_back(le<std::uint32_t>(sector.data() + 4 * i));
    difat_next = le<std::uint32_t>(sector.data() + sector_size - 4);
  }
  if (fat_list.size() < fat_sectors) return ole.error("the FAT sector list is incomplete");
  for (std::uint32_t s : fat_list) {
    if (!read_sector(s, sector)) return ole.error("unreadable FAT sector (truncated?)");
    for (std::size_t i = 0; i < sector_size / 4; ++i) ole.fat_.push_back(le<std::uint32_t>(sector.data() + 4 * i));
  }

  // Directory.
  auto dir_chain = ole.chain(ole.fat_, first_dir, sectors_in_file);
  if (!dir_chain) return dir_chain.error();
  std::vector<std::byte> dir;
  for (std::uint32_t s : dir_chain.value()) {
    if (!read_sector(s, sector)) return ole.error("unreadable directory sector (truncated?)");
    dir.insert(dir.end(), sector.begin(), sector.end());
  }
  const std::size_t entry_count = dir.size() / 128;
  if (entry_count == 0) return ole.error("the directory is empty");
  auto entry_at = [&](std::uint32_t i) { return dir.data() + static_cast<std::size_t>(i) * 128; };
  const std::byte* root = entry_at(0);
  if (static_cast<std::uint8_t>(root[66]) != 5) return ole.error("the first directory entry is not the root");
  const auto size_of = [&](const std::byte* e) {
    std::uint64_t size = le<std::uint64_t>(e + 120);
    if (ole.sector_shift_ == 9) size &= 0xFFFFFFFFull;  // version 3 files: the high half is undefined
    return size;
  };
  const std::uint64_t mini_stream_size = size_of(root);
  if (mini_stream_size > ole.file_size_) return ole.error("the mini stream is larger than the file");
  if (mini_stream_size > 0) {
    auto mini_chain = ole.chain(ole.fat_, le<std::uint32_t>(root + 116), sectors_in_file);
    if (!mini_chain) return mini_chain.error();
    ole.mini_stream_sectors_ = std::move(mini_chain).value();
    if (ole.mini_stream_sectors_.size() * sector_size < mini_stream_size) return ole.error("the mini stream is truncated");
  }
  if (mini_fat_sectors > 0) {
    auto mf_chain = ole.chain(ole.fat_, first_mini_fat, sectors_in_file);
    if (!mf_chain) return mf_chain.error();
    for (std::uint32_t s : mf_chain.value()) {
      if (!read_sector(s, sector)) return ole.error("unreadable mini FAT sector (truncated?)");
      for (std::size_t i = 0; i < sector_size / 4; ++i) ole.mini_fat_.push_back(le<std::uint32_t>(sector.data() + 4 * i));
    }
  }

  // Walk the storage tree (each storage's children form a binary tree of siblings).
  struct Pending { std::uint32_t id; std::string prefix; };
  std::vector<Pending> stack{{le<std::uint32_t>(root + 76), ""}};
  std::vector<bool> seen(entry_count, false);
  while (!stack.empty()) {
    const Pending p = stack.back();
    stack.pop_back();
    if (p.id == kNoStream) continue;
    if (p.id >= entry_count || seen[p.id]) return ole.error("the directory tree is corrupt");
    seen[p.id] = true;
    const std::byte* e = entry_at(p.id);
    const std::string name = p.prefix + utf16_name(e, le<std::uint16_t>(e + 64));
    const auto type = static_cast<std::uint8_t>(e[66]);
    stack.push_back({le<std::uint32_t>(e + 68), p.prefix});
    stack.push_back({le<std::uint32_t>(e + 72), p.prefix});
    if (type == 1) stack.push_back({le<std::uint32_t>(e + 76), name + "/"});
    if (type == 2) {
      ole.entries_[name] = {le<std::uint32_t>(e + 116), size_of(e)};
      ole.stream_sizes_[name] = size_of(e);
    }
  }
  return ole;
}

core::Result<SharedBytes> OleFile::read_stream(std::string_view name) const {
  const auto it = entries_.find(name);
  if (it == entries_.end()) return core::make_error(core::ErrorCode::kNotFound, name_ + ": stream " + std::string(name) + " is missing");
  const Entry& entry = it->second;
  if (entry.size > max_stream_bytes_) {
    return core::make_error(core::ErrorCode::kResourceExhausted, name_ + ": stream " + std::string(name) + " exceeds the size limit");
  }
  if (entry.size > file_size_) return error("stream " + std::string(name) + " is larger than the file");
  std::ifstream in(path_, std::ios::binary);
  if (!in) return core::make_error(core::ErrorCode::kIo, name_ + ": cannot be reopened");
  auto bytes = std::make_shared<Bytes>(entry.size);
  const std::uint64_t sector_size = std::uint64_t{1} << sector_shift_;
  if (entry.size == 0) return SharedBytes(std::move(bytes));
  if (entry.size < mini_cutoff_) {
    const std::uint64_t mini_size = std::uint64_t{1} << mini_shift_;
    auto sectors = chain(mini_fat_, entry.start, entry.size / mini_size + 2);
    if (!sectors) return sectors.error();
    if (sectors->size() * mini_size < entry.size) return error("stream " + std::string(name) + " is truncated");
    std::uint64_t done = 0;
    for (std::uint32_t m : sectors.value()) {
      const std::uint64_t at = static_cast<std::uint64_t>(m) * mini_size;  // offset in the mini stream
      const std::uint64_t big = at / sector_size;
      if (big >= mini_stream_sectors_.size()) return error("stream " + std::string(name) + " points outside the mini stream");
      const std::uint64_t file_offset = (mini_stream_sectors_[big] + 1ull) * sector_size + at % sector_size;
      const std::uint64_t count = std::min(mini_size, entry.size - done);
      if (!read_at(in, file_offset, bytes->data() + done, count)) return error("stream " + std::string(name) + " is truncated");
      done += count;
      if (done == entry.size) break;
    }
    return SharedBytes(std::move(bytes));
  }
  auto sectors = chain(fat_, entry.start, entry.size / sector_size + 2);
  if (!sectors) return sectors.error();
  if (sectors->size() * sector_size < entry.size) return error("stream " + std::string(name) + " is truncated");
  std::uint64_t done = 0;
  for (std::size_t i = 0; i < sectors->size() && done < entry.size;) {
    // Coalesce runs of consecutive sectors into one read.
    std::size_t run = 1;
    while (i + run < sectors->size() && (*sectors)[i + run] == (*sectors)[i] + run) ++run;
    const std::uint64_t count = std::min<std::uint64_t>(run * sector_size, entry.size - done);
    if (!read_at(in, ((*sectors)[i] + 1ull) * sector_size, bytes->data() + done, count)) {
      return error("stream " + std::string(name) + " is truncated");
    }
    done += count;
    i += run;
  }
  return SharedBytes(std::move(bytes));
}

}  // namespace fluocast::io
