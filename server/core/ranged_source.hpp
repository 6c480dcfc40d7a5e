#pragma once
// A VoxelSource that knows value ranges of boxes without reading voxels from disk (a sparse
// selection mask knows where it holds nothing). The bricked renderer asks it for each brick's
// range, so bricks that hold nothing are culled before any read or upload.
#include <array>
#include <optional>

#include <glm/vec3.hpp>

#include "core/volume.hpp"

namespace fluocast::core {

class RangedVoxelSource : public VoxelSource {
 public:
  // {min, max} of the stored values (storage units) in [origin, origin + size), or nullopt when
  // the source cannot tell without reading. Thread-safe like read_box.
  virtual std::optional<std::array<double, 2>> known_range(glm::ivec3 origin, glm::ivec3 size) const = 0;
};

}  // namespace fluocast::core
