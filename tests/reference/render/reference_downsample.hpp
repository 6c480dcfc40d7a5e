#pragma once
// CPU twin of render/level_pyramid.cpp's downsample, written independently: every input voxel is
// added to the output cell it falls in (scatter, double precision), then each cell is divided
// by its count. Integer types round half away from zero like std::lround.
#include <vector>

#include <glm/vec3.hpp>

#include "core/volume.hpp"

namespace fluocast::reference {

struct ReferenceLevel {
  glm::ivec3 dims{0};
  glm::dvec3 spacing_um{1.0};
  std::vector<double> values;  // x fastest
};

ReferenceLevel reference_downsample(const core::Volume& volume, glm::ivec3 factor);

}  // namespace fluocast::reference
