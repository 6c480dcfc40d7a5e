#pragma once
// Writes volumes as multipage, Deflate-compressed TIFF stacks that ImageJ/Fiji and fluocast's own
// reader (io::open_dataset) understand: one page per z slice, an ImageJ ImageDescription
// ("ImageJ=1.11a\nimages=Z\nslices=Z\nspacing=DZ\nunit=micron") and X/YResolution in pixels per
// micron, so the voxel size survives a round trip.
//
// Writes are atomic: the stack goes to a temporary file in the target's folder, is fsynced and then
// renamed over the target (and the folder fsynced), so a crash or an error never leaves a truncated
// file under the final name and never touches an existing file. Error messages name the target by
// its file name only (no folders, no temporary names).
//
// Voxel-size precision: z is written as text with 17 significant digits (exact); x and y go through
// TIFF RATIONALs that libtiff keeps as float, so they come back exactly when 1/size is a float
// (0.5, 0.25, 2, ...) and otherwise to about 1e-7 relative.
#include <cstdint>
#include <filesystem>
#include <span>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::io {

// u8, u16 or f32 (as IEEE float samples), the volume's dims and spacing_um().
core::Status write_tiff(const std::filesystem::path& path, const core::Volume& volume);

// A 32-bit unsigned label volume (0 = background), x-fastest, labels.size() == dims.x*dims.y*dims.z.
core::Status write_tiff_labels(const std::filesystem::path& path, glm::ivec3 dims, glm::dvec3 spacing_um,
                               std::span<const std::uint32_t> labels);

}  // namespace fluocast::io
