#pragma once
// The folder where gzip NRRD files too large to hold are inflated into raw copies that are then
// streamed (<--state-dir>/nrrd-cache), bounded across files by a byte cap: before a copy is
// written, the least recently used copies that no open dataset holds are removed. An open dataset
// holds its copy through a shared flock on its descriptor, so a copy in use is never removed, by
// this server or another one sharing the folder. Recency is a copy's modification time, which each
// open renews (the copy's contents never change after it is written).
#include <cstdint>
#include <filesystem>
#include <string>

#include "core/result.hpp"

namespace fluocast::io {

// The copies' file names end so; others in the folder (the writer's hidden temporary files) are
// neither counted nor removed.
inline constexpr std::string_view kInflatedCopySuffix = ".raw";

struct CopyRoom {
  std::uint64_t removed_files = 0;
  std::uint64_t removed_bytes = 0;
  std::uint64_t kept_bytes = 0;  // copies left in the folder
};

// Makes room for a copy of `bytes` in `folder`: removes unheld copies, least recently used first,
// until the copies left and `bytes` fit in `cap_bytes` (0 = no cap: nothing is removed).
// kResourceExhausted, naming `what` and the cap but no path, when the copy alone is larger than
// the cap or the copies held by open datasets leave no room; nothing held is touched then.
core::Result<CopyRoom> make_room_for_copy(const std::filesystem::path& folder, std::uint64_t bytes,
                                          std::uint64_t cap_bytes, const std::string& what);

// Opens `copy` read-only and holds it (a shared flock that lasts while the descriptor is open)
// and renews its time of use. The descriptor is the caller's to close. kNotFound when the copy is
// gone (removed between its writing and this call).
core::Result<int> open_held_copy(const std::filesystem::path& copy);

}  // namespace fluocast::io
