#pragma once
// Olympus OIF/OIB ini text: UTF-16LE with BOM (or plain UTF-8), "[Section]" and key=value
// lines, values optionally quoted. Keys are looked up by exact section and key name.
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "core/result.hpp"

namespace fluocast::io {

class IniFile {
 public:
  // Decodes the bytes (UTF-16LE/BE with BOM, else UTF-8) and parses; fails on binary junk.
  static core::Result<IniFile> parse(std::span<const std::byte> bytes);

  std::optional<std::string> get(std::string_view section, std::string_view key) const;
  std::optional<double> get_double(std::string_view section, std::string_view key) const;
  bool has_section(std::string_view section) const;
  std::size_t section_count() const { return sections_.size(); }

 private:
  std::map<std::string, std::map<std::string, std::string, std::less<>>, std::less<>> sections_;
};

// UTF-16 (with BOM) or UTF-8 bytes to UTF-8.
std::string decode_text(std::span<const std::byte> bytes);

}  // namespace fluocast::io
