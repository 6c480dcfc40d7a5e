#include "net/static_files.hpp"

#include <algorithm>
#include <array>
#include <system_error>
#include <utility>
#include <vector>

namespace fluocast::net {

namespace fs = std::filesystem;

namespace {

core::Error refused(std::string message) {
  return core::make_error(core::ErrorCode::kPermissionDenied, std::move(message));
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool is_inside(const fs::path& root, const fs::path& path) {
  auto r = root.begin();
  auto p = path.begin();
  for (; r != root.end(); ++r, ++p) {
    if (p == path.end() || *p != *r) return false;
  }
  return true;
}

std::string lower_extension(std::string_view file_name) {
  const auto dot = file_name.rfind('.');
  const auto slash = file_name.find_last_of('/');
  if (dot == std::string_view::npos || (slash != std::string_view::npos && dot < slash)) return {};
  std::string ext(file_name.substr(dot + 1));
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace

core::Result<std::string> percent_decode(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '%') {
      out += text[i];
      continue;
    }
    if (i + 2 >= text.size()) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "malformed percent escape in path");
    }
    const int hi = hex_value(text[i + 1]);
    const int lo = hex_value(text[i + 2]);
    if (hi < 0 || lo < 0) return core::make_error(core::ErrorCode::kInvalidArgument, "malformed percent escape in path");
    out += static_cast<char>(hi * 16 + lo);
    i += 2;
  }
  return out;
}

core::Result<StaticFiles> StaticFiles::open(const fs::path& root) {
  std::error_code ec;
  fs::path canonical = fs::canonical(root, ec);
  if (ec || !fs::is_directory(canonical, ec)) {
    return core::make_error(core::ErrorCode::kNotFound, "web root is not a directory");
  }
  return StaticFiles(std::move(canonical));
}

core::Result<fs::path> StaticFiles::existing_file_inside(const fs::path& candidate) const {
  std::error_code ec;
  fs::path resolved = fs::canonical(candidate, ec);
  if (ec) return core::make_error(core::ErrorCode::kNotFound, "not found");
  if (!is_inside(root_, resolved)) return refused("path leaves the web root");
  if (fs::is_directory(resolved, ec)) {
    resolved = fs::canonical(resolved / "index.html", ec);
    if (ec) return core::make_error(core::ErrorCode::kNotFound, "not found");
    if (!is_inside(root_, resolved)) return refused("path leaves the web root");
  }
  if (!fs::is_regular_file(resolved, ec)) return core::make_error(core::ErrorCode::kNotFound, "not found");
  return resolved;
}

core::Result<fs::path> StaticFiles::resolve(std::string_view target) const {
  const auto query = target.find_first_of("?#");
  std::string_view raw_path = target.substr(0, query);
  if (raw_path.empty() || raw_path.front() != '/') {
    return core::make_error(core::ErrorCode::kInvalidArgument, "request path must start with /");
  }
  auto decoded = percent_decode(raw_path);
  if (!decoded) return decoded.error();
  // Refuse instead of normalizing: nothing legitimate in our client needs these.
  for (unsigned char c : *decoded) {
    if (c < 0x20 || c == 0x7f || c == '\\') return refused("path contains forbidden characters");
  }
  std::vector<std::string_view> segments;
  std::string_view rest = *decoded;
  while (!rest.empty()) {
    const auto slash = rest.find('/');
    std::string_view segment = rest.substr(0, slash);
    rest = slash == std::string_view::npos ? std::string_view{} : rest.substr(slash + 1);
    if (segment.empty() || segment == ".") continue;
    if (segment == "..") return refused("path leaves the web root");
    segments.push_back(segment);
  }
  fs::path relative;
  for (auto segment : segments) relative /= fs::path(std::string(segment));
  if (relative.is_absolute() || relative.has_root_name()) return refused("absolute paths are not served");

  auto found = existing_file_inside(root_ / relative);
  if (found || found.error().code != core::ErrorCode::kNotFound) return found;
  // Client-side routes (no extension) get the app; missing assets stay 404.
  if (segments.empty() || lower_extension(segments.back()).empty()) return existing_file_inside(root_ / "index.html");
  return found;
}

std::string_view StaticFiles::mime_type(std::string_view file_name) {
  static constexpr std::array<std::pair<std::string_view, std::string_view>, 18> kTypes{{
      {"html", "text/html; charset=utf-8"},
      {"htm", "text/html; charset=utf-8"},
      {"js", "text/javascript; charset=utf-8"},
      {"mjs", "text/javascript; charset=utf-8"},
      {"css", "text/css; charset=utf-8"},
      {"json", "application/json"},
      {"map", "application/json"},
      {"svg", "image/svg+xml"},
      {"png", "image/png"},
      {"jpg", "image/jpeg"},
      {"jpeg", "image/jpeg"},
      {"ico", "image/vnd.microsoft.icon"},
      {"wasm", "application/wasm"},
      {"txt", "text/plain; charset=utf-8"},
      {"woff", "font/woff"},
      {"woff2", "font/woff2"},
      {"webmanifest", "application/manifest+json"},
      {"webp", "image/webp"},
  }};
  const std::string ext = lower_extension(file_name);
  for (const auto& [known, type] : kTypes) {
    if (ext == known) return type;
  }
  return "application/octet-stream";
}

}  // namespace fluocast::net
