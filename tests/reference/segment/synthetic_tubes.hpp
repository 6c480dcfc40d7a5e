#pragma once
// Procedural test volumes with known ground truth for the paint-selection tests and benchmarks:
// bright tubes running along y, separated by dim background, with deterministic noise.
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "core/volume.hpp"

namespace fluocast::reference {

struct Tube {
  double x = 0.0;       // centre line (voxel coordinates of the centre line, along y)
  double z = 0.0;
  double radius = 4.0;  // voxels
  int y0 = 0;           // first and last voxel row
  int y1 = 0;
};

struct TubeVolume {
  core::Volume volume;              // u8, or u16 with 12 significant bits when asked
  std::vector<core::Volume> truth;  // one u8 mask per tube (255 inside)
};

// Inside a tube: `bright` (0..1); elsewhere `dim`; ± noise amplitude (deterministic hash noise).
TubeVolume make_tube_volume(glm::ivec3 dims, const std::vector<Tube>& tubes, double bright = 0.8, double dim = 0.04,
                            double noise = 0.03, bool sixteen_bit = false, glm::dvec3 spacing = {1.0, 1.0, 1.0});

// Intersection over union of the selected (≥ 128) voxels of two u8 masks.
double mask_iou(const core::Volume& a, const core::Volume& b);
// Fraction of `truth`'s selected voxels that `mask` selects too.
double selected_fraction(const core::Volume& mask, const core::Volume& truth);
// Number of voxels whose u8 values differ by more than `tolerance`.
std::size_t count_differing(const core::Volume& a, const core::Volume& b, int tolerance = 0);
// Voxels selected (≥ 128) in exactly one of the masks.
std::size_t count_selection_differing(const core::Volume& a, const core::Volume& b);

}  // namespace fluocast::reference

#include "segment/brush.hpp"

namespace fluocast::reference {

// A stroke through the given voxel positions (continuous voxel coordinates), as drawn on a
// standard view of the volume with the given viewport: the positions are projected with the same
// math the engine inverts, so tests can say "paint over tube A" in voxel terms.
segment::StrokeRequest stroke_over_voxels(const core::Volume& volume, core::StandardView view,
                                          core::Projection projection, segment::Viewport viewport,
                                          const std::vector<glm::dvec3>& voxels, segment::BrushSettings brush = {},
                                          segment::BrushType type = segment::BrushType::kSelect);

}  // namespace fluocast::reference
