#pragma once
// The open-time pass over a channel that is streamed (issue #9): reads it once in bounded boxes,
// counted and cancellable through ReadProgress, for its value range and its coarse range grid
// (core::ValueRangeGrid), so the first frame already skips empty bricks.
#include <memory>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/value_range_grid.hpp"
#include "core/volume.hpp"
#include "io/read_progress.hpp"

namespace fluocast::io {

struct SourceSurvey {
  std::shared_ptr<const core::SurveyedSource> source;  // the source with its grid and granularity
  double min_value = 0.0;  // finite range (0, 0 when the channel holds no finite voxel)
  double max_value = 0.0;
};

// Reads `source` (a channel of `dims` and `type`) box by box, boxes of `step` voxels from the
// origin (clipped at the far border; the caller aligns them with chunks or planes), one box in
// memory at a time. `granularity`: what the surveyed source reports as its cheap read box.
core::Result<SourceSurvey> survey_source(std::shared_ptr<const core::VoxelSource> source, glm::ivec3 dims,
                                         core::DataType type, glm::ivec3 step, glm::ivec3 granularity,
                                         ReadProgress* progress);

// A streamed volume over the surveyed source, with the survey's range.
std::shared_ptr<core::Volume> surveyed_volume(const SourceSurvey& survey, glm::ivec3 dims, core::DataType type,
                                              glm::dvec3 spacing_um);

}  // namespace fluocast::io
