#include "io/source_survey.hpp"

#include <algorithm>
#include <optional>
#include <vector>

#include <glm/common.hpp>

#include "core/level_chain.hpp"

namespace fluocast::io {

namespace {

int round_up(int value, int multiple) { return (value + multiple - 1) / multiple * multiple; }

}  // namespace

core::Result<SourceSurvey> survey_source(std::shared_ptr<const core::VoxelSource> source, glm::ivec3 dims,
                                         core::DataType type, glm::ivec3 step, glm::ivec3 granularity,
                                         ReadProgress* progress, const SurveyLevels& levels) {
  if (!source || glm::any(glm::lessThan(dims, glm::ivec3(1))) || glm::any(glm::lessThan(step, glm::ivec3(1)))) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "a streamed channel needs a source, a size and a read step");
  }
  auto grid = std::make_shared<core::ValueRangeGrid>(dims, type);
  // The levels: boxes on whole blocks of the first kept level, so each average covers the voxels
  // the in-memory pyramid's does (the far border clips a block as it clips the channel).
  std::optional<core::ChannelLevelBuilder> builder;
  if (levels.kept_bytes > 0) {
    const core::LevelChainPlan plan =
        core::plan_level_chain(dims, levels.spacing_um, type, std::max(levels.channels, 1), levels.kept_bytes);
    if (plan.first_kept > 0) {
      for (int a = 0; a < 3; ++a) step[a] = round_up(step[a], plan.block[a]);
      builder.emplace(plan, type);
    }
  }
  std::vector<std::byte> storage;  // one box at a time, reused
  for (int z = 0; z < dims.z; z += step.z)
    for (int y = 0; y < dims.y; y += step.y)
      for (int x = 0; x < dims.x; x += step.x) {
        const glm::ivec3 origin(x, y, z);
        const glm::ivec3 size = glm::min(step, dims - origin);
        core::Volume box(size, type, levels.spacing_um, std::move(storage));
        if (auto s = source->read_box(origin, size, box.bytes()); !s) return s.error();
        if (auto s = advance_bytes(progress, box.byte_size()); !s) return s.error();  // counted, cancellable
        grid->merge_box(origin, size, box.bytes());
        if (builder) builder->add_box(origin, box);
        storage = box.release_bytes();
      }
  SourceSurvey survey;
  if (!grid->range(survey.min_value, survey.max_value)) survey.min_value = survey.max_value = 0.0;
  if (builder) survey.levels = builder->finish(0);  // significant bits: surveyed_volume's
  survey.source = std::make_shared<const core::SurveyedSource>(std::move(source), granularity, std::move(grid));
  return survey;
}

std::shared_ptr<core::Volume> surveyed_volume(const SourceSurvey& survey, glm::ivec3 dims, core::DataType type,
                                              glm::dvec3 spacing_um) {
  auto volume = std::make_shared<core::Volume>(core::Volume::streamed(dims, type, spacing_um, survey.source));
  volume->set_range(survey.min_value, survey.max_value);
  for (const auto& level : survey.levels) {
    if (level) level->set_significant_bits(volume->significant_bits());
  }
  return volume;
}

void attach_survey_levels(core::Timepoint& timepoint, const std::vector<SourceSurvey>& surveys) {
  if (surveys.empty() || surveys.front().levels.size() < 2) return;
  const std::size_t count = surveys.front().levels.size();
  for (const SourceSurvey& s : surveys) {
    if (s.levels.size() != count) return;
    for (std::size_t l = 0; l < count; ++l) {
      if ((s.levels[l] == nullptr) != (surveys.front().levels[l] == nullptr)) return;
    }
  }
  timepoint.levels.clear();
  for (std::size_t l = 1; l < count; ++l) {
    std::vector<std::shared_ptr<const core::Volume>> channels;
    if (surveys.front().levels[l]) {
      for (const SourceSurvey& s : surveys) channels.push_back(s.levels[l]);
    }
    timepoint.levels.push_back(std::move(channels));  // empty: the level was not kept (over the bound)
  }
}

std::size_t survey_levels_bytes(std::size_t streamed_levels_bytes, std::size_t stream_above_bytes) {
  return std::min(streamed_levels_bytes, stream_above_bytes / 2);
}

}  // namespace fluocast::io
