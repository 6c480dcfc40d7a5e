#pragma once
// Component analysis of a selection on a channel streamed from disk (issue #9 p5): the connected
// components of the selected voxels (u >= 0.5) of a sparse mask (segment/sparse_mask.hpp) and
// their statistics, computed brick by brick so that memory follows the selection, not the volume.
//
// Each allocated 32³ brick is labelled on its own (union-find over the brick); its local
// components get provisional IDs, and labels that touch across a brick border are merged in a
// union-find over those IDs. For that a brick keeps only its three far faces (32² IDs each) until
// every later brick that can touch it is done, and the channel is read one painted brick at a
// time (its intensities). Components are numbered 1..K in raster order of their first voxel, like
// label::connected_components, so the table equals analyze_components(connected_components(mask))
// of the whole volume exactly (integer sums; float channels to rounding).
//
// Bounds: provisional components, their sums and the kept faces may hold at most `max_bytes`;
// beyond it the analysis stops with kResourceExhausted (nothing is changed anywhere).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "label/components.hpp"
#include "segment/sparse_mask.hpp"

namespace fluocast::label {

struct SparseComponentOptions {
  Connectivity connectivity = Connectivity::k26;
  std::size_t max_bytes = std::size_t{256} << 20;
  // Called between bricks with (bricks done, bricks in all); false cancels (kCancelled).
  std::function<bool(std::size_t, std::size_t)> progress;
};

// One allocated brick's final IDs (0 = not selected), kSparseBrick³ x-fastest; voxels past the
// volume's end are 0. Called in brick index order after the table is known.
using SparseLabelVisitor = std::function<void(glm::ivec3 brick_origin, std::span<const std::uint32_t> ids)>;

struct SparseComponentResult {
  ComponentTable table;
  std::size_t bricks = 0;             // allocated bricks analysed
  std::size_t provisional = 0;        // local components before the merges across borders
  std::size_t peak_bytes = 0;         // bookkeeping at its largest (within max_bytes)
  std::size_t channel_voxels_read = 0;
};

// `intensity` (may be null) must have the mask's dims; it is read with read_box, one brick at a
// time, only where the mask has bricks. With `visit`, each allocated brick's final IDs are handed
// over (a second labelling pass over the bricks).
core::Result<SparseComponentResult> sparse_mask_components(const segment::SparseMask& mask,
                                                           const core::Volume* intensity,
                                                           const SparseComponentOptions& options = {},
                                                           const SparseLabelVisitor& visit = {});

}  // namespace fluocast::label
