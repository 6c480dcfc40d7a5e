#pragma once
// Maps request targets to files of the built web client, never outside it. The target is
// percent-decoded once; a decoded "..", backslash, NUL or control byte is refused before the
// filesystem is touched, and the final path is resolved with symlinks (std::filesystem::canonical)
// and must still lie inside the canonical root, so a symlink pointing out is refused too.
// Targets without a file extension that match no file fall back to index.html (client routes).
#include <filesystem>
#include <string>
#include <string_view>

#include "core/result.hpp"

namespace fluocast::net {

class StaticFiles {
 public:
  // The root must be an existing directory.
  static core::Result<StaticFiles> open(const std::filesystem::path& root);

  // A regular file inside the root for `target` ("/", "/assets/app.js?v=1", ...): kNotFound when
  // there is none, kInvalidArgument (or kPermissionDenied for escapes) for targets that try to leave.
  core::Result<std::filesystem::path> resolve(std::string_view target) const;

  const std::filesystem::path& root() const { return root_; }

  // Content-Type for a file name by its extension; application/octet-stream when unknown.
  static std::string_view mime_type(std::string_view file_name);

 private:
  explicit StaticFiles(std::filesystem::path root) : root_(std::move(root)) {}
  core::Result<std::filesystem::path> existing_file_inside(const std::filesystem::path& candidate) const;

  std::filesystem::path root_;  // canonical
};

// Percent-decodes a URL path; fails on malformed escapes. Exposed for tests.
core::Result<std::string> percent_decode(std::string_view text);

}  // namespace fluocast::net
