#pragma once
// Procedural ground truth for the label tests and benchmarks: touching round cells (bright centre,
// dimmer rim, a dip where two cells meet) with known labels, optionally moving between timepoints.
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "core/volume.hpp"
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

// Moves every cell by a seeded random step of at most max_step voxels (keeps cells inside).
CellScene moved(const CellScene& scene, double max_step, std::uint32_t seed);

}  // namespace fluocast::label::reference
