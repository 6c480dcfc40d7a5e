#pragma once
// Procedural ground truth for the label tests and benchmarks: touching round cells (bright centre,
// dimmer rim, a dip where two cells meet) with known labels, optionally moving between timepoints.
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "core/volume.hpp"
#include "label/brainbow.hpp"
#include "label/label_volume.hpp"

namespace fluocast::label::reference {

struct Cell {
  glm::dvec3 centre{0.0};  // voxels
  double radius = 5.0;     // voxels (x/y); z radius = radius * z_squash
};

struct CellScene {
  glm::ivec3 dims{48, 48, 24};
  glm::dvec3 spacing_um{0.5, 0.5, 1.0};
  double z_squash = 0.5;       // cells are flatter in z, like anisotropic confocal voxels
  double noise_amplitude = 0.0;  // uniform noise added, in normalized units
  std::uint32_t seed = 7;
  std::vector<Cell> cells;
};

// K cells on a jittered lattice so that neighbours touch; deterministic for a seed.
CellScene make_touching_cells(glm::ivec3 dims, int cells_x, int cells_y, int cells_z, std::uint32_t seed);

struct Rendered {
  core::Volume volume;  // u8
  LabelVolume truth;    // cell index + 1, 0 = background
};
Rendered render_cells(const CellScene& scene);

// Per truth cell the best IoU of any label; count = distinct nonzero labels.
struct TruthMatch {
  std::size_t label_count = 0;
  std::size_t truth_count = 0;
  double mean_iou = 0.0;
  double min_iou = 0.0;
  std::size_t cells_above_08 = 0;  // truth cells whose best IoU ≥ 0.8
};
TruthMatch match_to_truth(const LabelVolume& labels, const LabelVolume& truth);
// Each reference component's best IoU with any label, averaged weighted by the reference
// component's voxels (one-voxel fragments weigh what they hold): agreement of two labellings.
double weighted_matched_iou(const LabelVolume& labels, const LabelVolume& reference);

// Brainbow passes that segment these cells (cell measure, found on this scene family; see the
// label README): strict intensity falloff first, then a permissive pass with a size constraint.
std::vector<MergePass> cell_scene_passes();

// Moves every cell by a seeded common drift of at most max_step voxels per axis plus a jitter of a
// quarter of that (centres stay inside the volume).
CellScene moved(const CellScene& scene, double max_step, std::uint32_t seed);

// Tracking scored against truth: a true link is truth cell c (1..cell_count) at t and t+1; it is
// recovered when c's best-overlapping tracked label is the same nonzero track ID at both.
struct LinkRecovery {
  int links = 0;
  int recovered = 0;
};
LinkRecovery link_recovery(const std::vector<Rendered>& frames, const std::vector<LabelVolume>& tracked,
                           std::uint32_t cell_count);

}  // namespace fluocast::label::reference
