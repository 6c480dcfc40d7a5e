#pragma once
// The connected components of a paint selection and their statistics over its channel (issue #9
// p5, SPEC §7): what RunSelectionComponents makes the session's label set. A dense mask (a channel
// in memory) is labelled whole (connected_components + analyze_components); a sparse mask (a
// channel streamed from disk) brick by brick (sparse_mask_components), its IDs kept only for the
// painted bricks (render::HostLabelIds) so memory follows the selection. Both number components
// 1..K in raster order of their first voxel, so the two forms give the same table and IDs.
// Plain data, no GL: runs off the strand and off the render thread.
#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "label/components.hpp"
#include "label/label_volume.hpp"
#include "label/palette.hpp"
#include "render/host_label_ids.hpp"

namespace fluocast::label {

struct SelectionComponentOptions {
  Connectivity connectivity = Connectivity::k26;
  // Sparse masks: bookkeeping of the brick-wise analysis, and the painted bricks' IDs kept for the
  // overlay (2 B per voxel of a labelled brick); beyond either kResourceExhausted.
  std::size_t max_bookkeeping_bytes = std::size_t{256} << 20;
  std::size_t max_label_bytes = std::size_t{512} << 20;
  // Called now and then with the fraction done; false cancels (kCancelled).
  std::function<bool(double)> progress;
};

struct SelectionComponents {
  ComponentTable table;
  std::vector<Rgb8> lookup;  // colour per ID (entry 0 black): a fluorescent palette entry per component
  ColorTable colors;
  // Exactly one of them: the IDs of a dense mask, or of a sparse mask's painted bricks.
  std::shared_ptr<const LabelVolume> dense;
  std::shared_ptr<const render::HostLabelIds> sparse;
  std::size_t bricks = 0;  // sparse: painted bricks analysed
  // threshold_components: channel voxels read to find the foreground, and 32³ bricks the
  // open-time range grid showed to lie below the threshold (never read for it).
  std::size_t threshold_voxels_read = 0;
  std::size_t bricks_skipped = 0;
};

// `mask`: a selection (u8, kSelectedLevel and above = selected), dense or sparse
// (segment::SparseMask); `intensity` (may be null) has its dims; a streamed intensity needs a
// sparse mask (it is read one painted brick at a time). An empty selection is kNotFound.
core::Result<SelectionComponents> selection_components(const core::Volume& mask, const core::Volume* intensity,
                                                       const SelectionComponentOptions& options = {});

struct ThresholdComponentOptions : SelectionComponentOptions {
  std::size_t max_mask_bytes = std::size_t{256} << 20;  // the foreground bricks, as a sparse mask
  std::size_t max_read_bytes = std::size_t{64} << 20;   // one read of the channel (a slab of rows)
};

// RunBrainbow on a channel streamed from disk (issue #9 p5): the connected components of the
// voxels Brainbow counts as foreground (normalized intensity, SPEC §1, at or above `threshold`),
// found slab by slab (32 planes, rows bounded by max_read_bytes) without the whole channel in
// memory; bricks whose open-time range grid (core::SurveyedSource) lies below the threshold are
// never read. The foreground becomes a sparse mask and is analysed like a selection. No ID merging
// passes: touching cells stay one component (the in-memory Brainbow splits them).
core::Result<SelectionComponents> threshold_components(const core::Volume& channel, float threshold,
                                                       const ThresholdComponentOptions& options = {});

}  // namespace fluocast::label
