#pragma once
// Procedural time series for the tracking tests and benchmarks (issue #9 p5): solid bright balls in
// a dark u8 volume over four timepoints, with every tracking event — a moving cell, a split, a
// merge, a birth and a death — laid out relative to the volume's size so a large volume holds the
// same story in many 32³ bricks and most bricks stay empty.
#include <vector>

#include <glm/vec3.hpp>

#include "core/volume.hpp"
#include "label/sparse_tracking.hpp"

namespace fluocast::label::reference {

inline constexpr int kEventSeriesTimepoints = 4;

// Timepoint t (0..3) of the series in a volume of `dims` (each at least 48 voxels in x and y and
// 16 in z). Voxels inside a ball are 200, all others 0 (any threshold in (0, 200/255] segments it).
core::Volume event_series_timepoint(glm::ivec3 dims, int t);

// Threshold components (label::threshold_components) as the labeller of track_sparse: no Brainbow,
// touching cells stay one component, and threshold_mask + connected_components label a whole
// volume the same, so tests and benchmarks compare the trackers alone on equal labels.
SparseLabeller threshold_labeller(float threshold);

}  // namespace fluocast::label::reference
