#include "io/source_survey.hpp"

#include <algorithm>
#include <vector>

#include <glm/common.hpp>

namespace fluocast::io {

core::Result<SourceSurvey> survey_source(std::shared_ptr<const core::VoxelSource> source, glm::ivec3 dims,
                                         core::DataType type, glm::ivec3 step, glm::ivec3 granularity,
                                         ReadProgress* progress) {
  if (!source || glm::any(glm::lessThan(dims, glm::ivec3(1))) || glm::any(glm::lessThan(step, glm::ivec3(1)))) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "a streamed channel needs a source, a size and a read step");
  }
  auto grid = std::make_shared<core::ValueRangeGrid>(dims, type);
  const std::size_t bpv = core::bytes_per_voxel(type);
  std::vector<std::byte> box;
  for (int z = 0; z < dims.z; z += step.z)
    for (int y = 0; y < dims.y; y += step.y)
      for (int x = 0; x < dims.x; x += step.x) {
        const glm::ivec3 origin(x, y, z);
        const glm::ivec3 size = glm::min(step, dims - origin);
        box.resize(static_cast<std::size_t>(size.x) * static_cast<std::size_t>(size.y) * static_cast<std::size_t>(size.z) * bpv);
        if (auto s = source->read_box(origin, size, box); !s) return s.error();
        if (auto s = advance_bytes(progress, box.size()); !s) return s.error();  // counted, cancellable
        grid->merge_box(origin, size, box);
      }
  SourceSurvey survey;
  if (!grid->range(survey.min_value, survey.max_value)) survey.min_value = survey.max_value = 0.0;
  survey.source = std::make_shared<const core::SurveyedSource>(std::move(source), granularity, std::move(grid));
  return survey;
}

std::shared_ptr<core::Volume> surveyed_volume(const SourceSurvey& survey, glm::ivec3 dims, core::DataType type,
                                              glm::dvec3 spacing_um) {
  auto volume = std::make_shared<core::Volume>(core::Volume::streamed(dims, type, spacing_um, survey.source));
  volume->set_range(survey.min_value, survey.max_value);
  return volume;
}

}  // namespace fluocast::io
