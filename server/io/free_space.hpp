#pragma once
// A disk-space check before a large file is written (a derived channel, an inflated NRRD cache):
// a write that would fill the disk fails before it starts, with a clear error, instead of
// leaving the folder full and a job half done.
#include <cstdint>
#include <filesystem>
#include <string_view>

#include "core/result.hpp"

namespace fluocast::io {

// Room the checks leave free for everything else (the state directory's other files, logs).
inline constexpr std::uint64_t kFreeSpaceReserveBytes = std::uint64_t{64} << 20;

// kResourceExhausted unless `folder`'s file system has `bytes` plus `reserve_bytes` available.
// `what` names the file for the message ("the new channel"); the message names no path.
core::Status require_free_space(const std::filesystem::path& folder, std::uint64_t bytes, std::string_view what,
                                std::uint64_t reserve_bytes = kFreeSpaceReserveBytes);

}  // namespace fluocast::io
