#pragma once
// A one-channel raw NRRD written in slabs of whole planes (issue #9: a derived channel of
// streamed channels is never held whole). The header comes first, then the voxels x fastest,
// little-endian; the file appears under its name only once every voxel is written
// (io::AtomicFileWriter), and only if the disk has room for it (io::require_free_space).
// io::open_dataset reads it back, streamed when it is over the streaming bound.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "io/atomic_file.hpp"
#include "io/free_space.hpp"

namespace fluocast::io {

class RawNrrdWriter {
 public:
  // `what` names the file in messages ("the new channel"); messages name no path.
  static core::Result<RawNrrdWriter> create(const std::filesystem::path& target, glm::ivec3 dims, core::DataType type,
                                            glm::dvec3 spacing_um, std::string what,
                                            std::uint64_t reserve_bytes = kFreeSpaceReserveBytes);
  // The next voxels in file order (whole voxels; host byte order, which is little-endian here).
  core::Status write(std::span<const std::byte> voxels);
  // Every voxel must have been written; then the file takes its name.
  core::Status commit();
  std::uint64_t voxel_bytes() const { return voxel_bytes_; }

 private:
  RawNrrdWriter(AtomicFileWriter file, std::uint64_t voxel_bytes, std::size_t header_bytes, std::string what)
      : file_(std::move(file)), voxel_bytes_(voxel_bytes), header_bytes_(header_bytes), what_(std::move(what)) {}

  AtomicFileWriter file_;
  std::uint64_t voxel_bytes_;
  std::size_t header_bytes_;
  std::string what_;
};

}  // namespace fluocast::io
