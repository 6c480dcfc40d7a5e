#pragma once
// The TIFF writer of io/tiff_writer.hpp fed one z plane at a time, for volumes that are never
// whole in memory (the selection of a channel streamed from disk, issue #9 p5): the same pages,
// strips, compression and metadata as write_tiff, so the file is byte for byte what write_tiff
// writes for the same voxels, while only one plane (and one strip) is held at a time.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <span>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::io {

// Fills `plane` (dims.x * dims.y samples of `type`, x fastest) with slice z; an error ends the
// write (the target is left as it was).
using PlaneReader = std::function<core::Status(int z, std::span<std::byte> plane)>;

// u8, u16 or f32; errors as write_tiff's.
core::Status write_tiff_planes(const std::filesystem::path& path, glm::ivec3 dims, glm::dvec3 spacing_um,
                               core::DataType type, const PlaneReader& read_plane);

}  // namespace fluocast::io
