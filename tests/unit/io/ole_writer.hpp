#pragma once
// Test fixture: a minimal version-3 OLE2 compound file writer (512-byte sectors, no DIFAT),
// enough to build OIB files at test time. Streams under 4096 bytes go to the mini stream, as
// FluoView writes them. Storages are created from the path prefixes ("Storage00001/Stream00001").
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace fluocast::io::test {

inline std::string write_ole(const std::vector<std::pair<std::string, std::string>>& streams) {
  constexpr std::uint32_t kEnd = 0xFFFFFFFE, kFree = 0xFFFFFFFF, kFatSect = 0xFFFFFFFD, kNone = 0xFFFFFFFF;
  struct Entry {
    std::string name;
    std::uint8_t type;  // 1 storage, 2 stream, 5 root
    std::uint32_t left = kNone, right = kNone, child = kNone, start = kEnd;
    std::uint64_t size = 0;
    const std::string* data = nullptr;
  };
  std::vector<Entry> entries{{"Root Entry", 5}};
  std::map<std::string, std::uint32_t> storages{{"", 0}};
  auto add_child = [&](std::uint32_t parent, std::uint32_t child) {
    // Children as a right-leaning chain of siblings: valid for readers that walk the tree.
    if (entries[parent].child == kNone) { entries[parent].child = child; return; }
    std::uint32_t at = entries[parent].child;
    while (entries[at].right != kNone) at = entries[at].right;
    entries[at].right = child;
  };
  for (const auto& [path, data] : streams) {
    std::uint32_t parent = 0;
    std::string prefix;
    std::size_t from = 0;
    for (std::size_t slash; (slash = path.find('/', from)) != std::string::npos; from = slash + 1) {
      prefix = path.substr(0, slash);
      auto it = storages.find(prefix);
      if (it == storages.end()) {
        entries.push_back({path.substr(from, slash - from), 1});
        const auto id = static_cast<std::uint32_t>(entries.size() - 1);
        add_child(parent, id);
        it = storages.emplace(prefix, id).first;
      }
      parent = it->second;
    }
    Entry e{path.substr(from), 2};
    e.size = data.size();
    e.data = &data;
    entries.push_back(e);
    add_child(parent, static_cast<std::uint32_t>(entries.size() - 1));
  }
  // Mini stream and mini FAT for small streams.
  std::string mini;
  std::vector<std::uint32_t> mini_fat;
  for (auto& e : entries) {
    if (e.type != 2 || e.size == 0 || e.size >= 4096) continue;
    e.start = static_cast<std::uint32_t>(mini.size() / 64);
    const auto count = static_cast<std::uint32_t>((e.size + 63) / 64);
    for (std::uint32_t i = 0; i < count; ++i) mini_fat.push_back(i + 1 < count ? e.start + i + 1 : kEnd);
    mini += *e.data;
    mini.resize((mini.size() + 63) / 64 * 64, '\0');
  }
  std::string mini_fat_bytes(mini_fat.size() * 4, '\0');
  std::memcpy(mini_fat_bytes.data(), mini_fat.data(), mini_fat_bytes.size());
  // Blobs laid out sector by sector: big streams, mini stream, mini FAT, directory.
  std::vector<std::string> blobs;
  std::vector<std::uint32_t> starts;
  std::uint32_t next = 0;
  auto place = [&](const std::string& bytes) {
    if (bytes.empty()) return kEnd;
    const std::uint32_t start = next;
    std::string padded = bytes;
    padded.resize((bytes.size() + 511) / 512 * 512, '\0');
    next += static_cast<std::uint32_t>(padded.size() / 512);
    blobs.push_back(std::move(padded));
    starts.push_back(start);
    return start;
  };
  for (auto& e : entries) {
    if (e.type == 2 && e.size >= 4096) e.start = place(*e.data);
  }
  entries[0].start = place(mini);
  entries[0].size = mini.size();
  const std::uint32_t mini_fat_start = place(mini_fat_bytes);
  const auto mini_fat_sectors = static_cast<std::uint32_t>((mini_fat_bytes.size() + 511) / 512);
  std::string dir(entries.size() * 128, '\0');
  for (std::size_t i = 0; i < entries.size(); ++i) {
    char* d = dir.data() + i * 128;
    const Entry& e = entries[i];
    for (std::size_t c = 0; c < e.name.size() && c < 31; ++c) d[c * 2] = e.name[c];
    const auto name_bytes = static_cast<std::uint16_t>((std::min<std::size_t>(e.name.size(), 31) + 1) * 2);
    std::memcpy(d + 64, &name_bytes, 2);
    d[66] = static_cast<char>(e.type);
    d[67] = 1;
    std::memcpy(d + 68, &e.left, 4);
    std::memcpy(d + 72, &e.right, 4);
    std::memcpy(d + 76, &e.child, 4);
    std::memcpy(d + 116, &e.start, 4);
    const auto size32 = static_cast<std::uint32_t>(e.size);
    std::memcpy(d + 120, &size32, 4);
  }
  const std::uint32_t dir_start = place(dir);
  // FAT: chains for every blob, then the FAT's own sectors.
  std::uint32_t fat_sectors = 1;
  while ((next + fat_sectors) > fat_sectors * 128) ++fat_sectors;
  std::vector<std::uint32_t> fat(fat_sectors * 128, kFree);
  for (std::size_t b = 0; b < blobs.size(); ++b) {
    const auto count = static_cast<std::uint32_t>(blobs[b].size() / 512);
    for (std::uint32_t i = 0; i < count; ++i) fat[starts[b] + i] = i + 1 < count ? starts[b] + i + 1 : kEnd;
  }
  for (std::uint32_t i = 0; i < fat_sectors; ++i) fat[next + i] = kFatSect;
  std::string header(512, '\0');
  const unsigned char signature[8] = {0xD0, 0xCF, 0x11, 0xE0, 0xA1, 0xB1, 0x1A, 0xE1};
  std::memcpy(header.data(), signature, 8);
  auto put16 = [&](std::size_t at, std::uint16_t v) { std::memcpy(header.data() + at, &v, 2); };
  auto put32 = [&](std::size_t at, std::uint32_t v) { std::memcpy(header.data() + at, &v, 4); };
  put16(0x18, 0x3E);
  put16(0x1A, 3);
  put16(0x1C, 0xFFFE);
  put16(0x1E, 9);
  put16(0x20, 6);
  put32(0x2C, fat_sectors);
  put32(0x30, dir_start);
  put32(0x38, 4096);
  put32(0x3C, mini_fat_start);
  put32(0x40, mini_fat_sectors);
  put32(0x44, kEnd);
  put32(0x48, 0);
  for (int i = 0; i < 109; ++i) put32(0x4C + 4 * i, i < static_cast<int>(fat_sectors) ? next + i : kFree);
  std::string out = header;
  for (const auto& b : blobs) out += b;
  std::string fat_bytes(fat.size() * 4, '\0');
  std::memcpy(fat_bytes.data(), fat.data(), fat_bytes.size());
  out += fat_bytes;
  return out;
}

}  // namespace fluocast::io::test
