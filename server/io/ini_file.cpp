#include "io/ini_file.hpp"

#include "io/text_utils.hpp"

namespace fluocast::io {

namespace {
void append_utf8(std::string& out, std::uint32_t code) {
  if (code < 0x80) {
    out += static_cast<char>(code);
  } else if (code < 0x800) {
    out += static_cast<char>(0xC0 | (code >> 6));
    out += static_cast<char>(0x80 | (code & 0x3F));
  } else if (code < 0x10000) {
    out += static_cast<char>(0xE0 | (code >> 12));
    out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (code & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (code >> 18));
    out += static_cast<char>(0x80 | ((code >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (code & 0x3F));
  }
}
}  // namespace

std::string decode_text(std::span<const std::byte> bytes) {
  const auto u8 = [&](std::size_t i) { return static_cast<unsigned char>(bytes[i]); };
  std::string out;
  if (bytes.size() >= 2 && ((u8(0) == 0xFF && u8(1) == 0xFE) || (u8(0) == 0xFE && u8(1) == 0xFF))) {
    const bool little = u8(0) == 0xFF;
    out.reserve(bytes.size() / 2);
    for (std::size_t i = 2; i + 1 < bytes.size(); i += 2) {
      std::uint32_t unit = little ? (u8(i) | (u8(i + 1) << 8)) : ((u8(i) << 8) | u8(i + 1));
      if (unit >= 0xD800 && unit < 0xDC00 && i + 3 < bytes.size()) {
        const std::uint32_t low = little ? (u8(i + 2) | (u8(i + 3) << 8)) : ((u8(i + 2) << 8) | u8(i + 3));
        if (low >= 0xDC00 && low < 0xE000) {
          unit = 0x10000 + ((unit - 0xD800) << 10) + (low - 0xDC00);
          i += 2;
        }
      }
      append_utf8(out, unit);
    }
    return out;
  }
  std::size_t start = bytes.size() >= 3 && u8(0) == 0xEF && u8(1) == 0xBB && u8(2) == 0xBF ? 3 : 0;
  out.assign(reinterpret_cast<const char*>(bytes.data()) + start, bytes.size() - start);
  return out;
}

core::Result<IniFile> IniFile::parse(std::span<const std::byte> bytes) {
  const std::string text = decode_text(bytes);
  if (text.find('\0') != std::string::npos) {
    return core::make_error(core::ErrorCode::kCorruptData, "the settings text contains binary data");
  }
  IniFile ini;
  std::map<std::string, std::string, std::less<>>* current = nullptr;
  std::string_view rest = text;
  while (!rest.empty()) {
    const auto eol = rest.find('\n');
    const std::string_view line = trim(rest.substr(0, eol));
    rest = eol == std::string_view::npos ? std::string_view{} : rest.substr(eol + 1);
    if (line.empty() || line.front() == ';') continue;
    if (line.front() == '[' && line.back() == ']') {
      current = &ini.sections_[std::string(trim(line.substr(1, line.size() - 2)))];
      continue;
    }
    const auto eq = line.find('=');
    if (eq == std::string_view::npos || !current) continue;
    std::string_view value = trim(line.substr(eq + 1));
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"') value = value.substr(1, value.size() - 2);
    (*current)[std::string(trim(line.substr(0, eq)))] = std::string(value);
  }
  if (ini.sections_.empty()) return core::make_error(core::ErrorCode::kCorruptData, "the settings text has no sections");
  return ini;
}

std::optional<std::string> IniFile::get(std::string_view section, std::string_view key) const {
  const auto s = sections_.find(section);
  if (s == sections_.end()) return std::nullopt;
  const auto k = s->second.find(key);
  if (k == s->second.end()) return std::nullopt;
  return k->second;
}

std::optional<double> IniFile::get_double(std::string_view section, std::string_view key) const {
  auto v = get(section, key);
  if (!v) return std::nullopt;
  return parse_double(*v);
}

bool IniFile::has_section(std::string_view section) const { return sections_.find(section) != sections_.end(); }

}  // namespace fluocast::io
