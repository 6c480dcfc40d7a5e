#pragma once
// The open-time pass over a channel that is streamed (issue #9): reads it once in bounded boxes,
// counted and cancellable through ReadProgress, for its value range and its coarse range grid
// (core::ValueRangeGrid), so the first frame already skips empty bricks; in the same pass it can
// make the channel's coarse pyramid levels (core::ChannelLevelBuilder), so the renderer needs no
// second full read for its interactive tier.
#include <cstddef>
#include <memory>
#include <vector>

#include <glm/vec3.hpp>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/value_range_grid.hpp"
#include "core/volume.hpp"
#include "io/read_progress.hpp"

namespace fluocast::io {

struct SourceSurvey {
  std::shared_ptr<const core::SurveyedSource> source;  // the source with its grid and granularity
  double min_value = 0.0;  // finite range (0, 0 when the channel holds no finite voxel)
  double max_value = 0.0;
  // The pyramid levels made in the pass, index = level ([0], the base, and the levels finer than
  // the first kept one are null); empty when none was asked for or none fits.
  std::vector<std::shared_ptr<core::Volume>> levels;
};

// What levels the pass makes: those build_pyramid makes for a channel of this voxel size, from
// the finest that fits `kept_bytes` together with every coarser level of all `channels` of the
// timepoint (the bound covers the timepoint; 0 = no levels).
struct SurveyLevels {
  glm::dvec3 spacing_um{1.0};
  int channels = 1;
  std::size_t kept_bytes = 0;
};

// Reads `source` (a channel of `dims` and `type`) box by box, boxes of `step` voxels from the
// origin (clipped at the far border; the caller aligns them with chunks or planes), one box in
// memory at a time. `granularity`: what the surveyed source reports as its cheap read box.
// With `levels`, the step is rounded up to whole blocks of the first kept level, and each box is
// also averaged into it; the kept levels are held (at most levels.kept_bytes / channels).
core::Result<SourceSurvey> survey_source(std::shared_ptr<const core::VoxelSource> source, glm::ivec3 dims,
                                         core::DataType type, glm::ivec3 step, glm::ivec3 granularity,
                                         ReadProgress* progress, const SurveyLevels& levels = {});

// A streamed volume over the surveyed source, with the survey's range (its levels take the
// volume's significant bits, as build_pyramid's do).
std::shared_ptr<core::Volume> surveyed_volume(const SourceSurvey& survey, glm::ivec3 dims, core::DataType type,
                                              glm::dvec3 spacing_um);

// Files the levels the surveys of a timepoint's channels made (one survey per channel, in order)
// as Timepoint::levels, finest first from level 1; a level not kept is an empty entry. Nothing is
// filed unless every channel has the same levels. The renderer draws them as a file's levels.
void attach_survey_levels(core::Timepoint& timepoint, const std::vector<SourceSurvey>& surveys);

// The levels bound for a streamed timepoint's open pass: OpenOptions::streamed_levels_bytes, and
// at most half the streaming bound (the host cache must be able to hold the timepoint).
std::size_t survey_levels_bytes(std::size_t streamed_levels_bytes, std::size_t stream_above_bytes);

}  // namespace fluocast::io
