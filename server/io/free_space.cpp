#include "io/free_space.hpp"

#include <cmath>
#include <cstdint>
#include <string>

namespace fluocast::io {

namespace {

std::string mib(std::uint64_t bytes) {
  return std::to_string(static_cast<long long>(std::ceil(static_cast<double>(bytes) / 1048576.0))) + " MiB";
}

}  // namespace

core::Status require_free_space(const std::filesystem::path& folder, std::uint64_t bytes, std::string_view what,
                                std::uint64_t reserve_bytes) {
  std::error_code ec;
  const std::filesystem::space_info space = std::filesystem::space(folder, ec);
  if (ec) {
    return core::make_error(core::ErrorCode::kIo, "cannot tell the free disk space for " + std::string(what));
  }
  const std::uint64_t needed = bytes > UINT64_MAX - reserve_bytes ? UINT64_MAX : bytes + reserve_bytes;
  if (space.available < needed) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "not enough free disk space for " + std::string(what) + ": it needs " + mib(bytes) +
                                " and " + mib(space.available) + " are free (" + mib(reserve_bytes) +
                                " are kept in reserve); free some space in the server's state directory");
  }
  return {};
}

}  // namespace fluocast::io
