#pragma once
// The built-in demo: a deterministic procedural confocal-like stack, so `fluocast serve --demo`
// and the tests need no files. Three 16-bit channels holding 12 significant bits, anisotropic
// voxels: branching neurite-like tubes (ch 0), nucleus-like blobs (ch 1), a striated muscle band
// (ch 2), with shot noise and intensity falling with depth.
#include <cstdint>
#include <memory>

#include <glm/vec3.hpp>

#include "core/dataset.hpp"

namespace fluocast::core {

struct DemoOptions {
  glm::ivec3 dims{256, 256, 64};
  glm::dvec3 voxel_size_um{0.4, 0.4, 1.2};
  std::uint32_t seed = 20261212;
  bool noise = true;
};

std::shared_ptr<Dataset> make_demo_dataset(const DemoOptions& options = {});

}  // namespace fluocast::core
