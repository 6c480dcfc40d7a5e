#pragma once
// The on-disk form of a sparse selection mask (issue #9 p5: selections of channels streamed from
// disk survive a restart). Only the allocated bricks are written, one record each, so writing and
// reading hold one brick at a time beside the mask itself:
//
//   header  "FCSPMASK", u32 version (1), u32 brick edge (32), i32 dims[3], f64 spacing_um[3],
//           u32 brick count, u32 CRC-32 of the header's previous bytes
//   brick   u32 index, u32 payload bytes, u64 selected, u64 nonzero, u64 value sum,
//           f64 intensity sum, i32 lo[3], i32 hi[3], u32 CRC-32 of the record's previous fields and
//           the payload, payload = zlib (deflate) of the brick's 32³ u8 voxels
//   trailer "FCSPEND!", u32 brick count
//
// All little-endian. A file that is truncated, foreign, of another version or brick edge, of
// other dimensions, fails a checksum, or holds more than the caller's byte bound is refused with
// a clear error (no paths in it) and nothing is built. The writer goes through io::AtomicFileWriter:
// the old file stays until the new one is complete.
#include <cstddef>
#include <filesystem>
#include <memory>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "segment/sparse_mask.hpp"

namespace fluocast::segment {

inline constexpr std::uint32_t kSparseMaskFileVersion = 1;

core::Status write_sparse_mask(const std::filesystem::path& path, const SparseMask& mask);

// `dims` must match the stored ones; a mask of more than `max_bytes` (SparseMask::bytes()) is
// refused with kResourceExhausted before any brick is read.
core::Result<std::shared_ptr<const SparseMask>> read_sparse_mask(const std::filesystem::path& path, glm::ivec3 dims,
                                                                 std::size_t max_bytes);

}  // namespace fluocast::segment
