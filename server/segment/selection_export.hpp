#pragma once
// TIFF export of a selection (issue #6 p4; issue #9 p5 for channels streamed from disk): the mask
// binarized (255 selected, 0 elsewhere) as an 8-bit Deflate TIFF stack with the mask's dims and
// voxel size — what binarize_mask + io::write_tiff give — written one z plane at a time through
// the mask's read_box, so a sparse mask (segment/sparse_mask.hpp) is never made whole: memory is
// one plane of the volume.
#include <filesystem>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::segment {

core::Status write_selection_tiff(const std::filesystem::path& path, const core::Volume& mask);

}  // namespace fluocast::segment
