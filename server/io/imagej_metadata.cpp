#include "io/imagej_metadata.hpp"

#include <limits>

#include "io/text_utils.hpp"

namespace fluocast::io {

namespace {
void append_utf8(std::string& out, unsigned code) {
  if (code < 0x80) {
    out += static_cast<char>(code);
  } else if (code < 0x800) {
    out += static_cast<char>(0xC0 | (code >> 6));
    out += static_cast<char>(0x80 | (code & 0x3F));
  } else {
    out += static_cast<char>(0xE0 | (code >> 12));
    out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (code & 0x3F));
  }
}

int clamp_count(long long v) {
  if (v < 0) return -1;  // rejected later by the reader's shape check
  return v > std::numeric_limits<int>::max() ? std::numeric_limits<int>::max() : static_cast<int>(v);
}
}  // namespace

std::string unescape_java_unicode(std::string_view text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\\' && i + 5 < text.size() && (text[i + 1] == 'u' || text[i + 1] == 'U')) {
      unsigned code = 0;
      bool valid = true;
      for (std::size_t k = 2; k < 6; ++k) {
        const char c = text[i + k];
        code <<= 4;
        if (c >= '0' && c <= '9') code |= static_cast<unsigned>(c - '0');
        else if (c >= 'a' && c <= 'f') code |= static_cast<unsigned>(c - 'a' + 10);
        else if (c >= 'A' && c <= 'F') code |= static_cast<unsigned>(c - 'A' + 10);
        else valid = false;
      }
      if (valid) {
        append_utf8(out, code);
        i += 5;
        continue;
      }
    }
    out += text[i];
  }
  return out;
}

std::optional<ImageJMetadata> parse_imagej_description(std::string_view text) {
  if (text.substr(0, 7) != "ImageJ=") return std::nullopt;
  ImageJMetadata m;
  bool has_images = false, has_slices = false;
  std::optional<double> interval;
  while (!text.empty()) {
    const auto eol = text.find('\n');
    const std::string_view line = trim(text.substr(0, eol));
    text = eol == std::string_view::npos ? std::string_view{} : text.substr(eol + 1);
    const auto eq = line.find('=');
    if (eq == std::string_view::npos) continue;
    const std::string_view key = trim(line.substr(0, eq));
    const std::string_view value = trim(line.substr(eq + 1));
    if (key == "images") {
      if (auto v = parse_integer(value)) { m.images = clamp_count(*v); has_images = true; }
    } else if (key == "channels") {
      if (auto v = parse_integer(value)) m.channels = clamp_count(*v);
    } else if (key == "slices") {
      if (auto v = parse_integer(value)) { m.slices = clamp_count(*v); has_slices = true; }
    } else if (key == "frames") {
      if (auto v = parse_integer(value)) m.frames = clamp_count(*v);
    } else if (key == "spacing") {
      m.spacing = parse_double(value);
    } else if (key == "unit") {
      m.unit = unescape_java_unicode(value);
    } else if (key == "finterval") {
      interval = parse_double(value);
    }
  }
  // A plain ImageJ stack says only images=N: those are slices.
  if (has_images && !has_slices && m.channels == 1 && m.frames == 1) m.slices = m.images;
  if (interval && *interval > 0.0) m.frame_interval_s = interval;
  return m;
}

}  // namespace fluocast::io
