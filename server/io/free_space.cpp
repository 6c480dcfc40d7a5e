#include "io/free_space.hpp"

#include <cstdint>
#include <string>

#include "io/text_utils.hpp"

namespace fluocast::io {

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
                            "not enough free disk space for " + std::string(what) + ": it needs " + mib_text(bytes) +
                                " and " + mib_text(space.available) + " are free (" + mib_text(reserve_bytes) +
                                " are kept in reserve); free some space in the server's state directory");
  }
  return {};
}

}  // namespace fluocast::io
