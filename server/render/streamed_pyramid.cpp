#include "render/streamed_pyramid.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>

#include "core/level_chain.hpp"
#include "core/value_range_grid.hpp"

namespace fluocast::render {

namespace {

std::size_t voxels(glm::ivec3 d) {
  return static_cast<std::size_t>(d.x) * static_cast<std::size_t>(d.y) * static_cast<std::size_t>(d.z);
}

int round_up(int value, int multiple) { return (value + multiple - 1) / multiple * multiple; }

// The base box edges: whole read granules (chunks, planes), whole blocks of the first kept level,
// then widened along x, y, z in turn while under `box_bytes`.
glm::ivec3 box_edges(glm::ivec3 dims, glm::ivec3 granule, glm::ivec3 block, std::size_t bpv, std::size_t box_bytes) {
  glm::ivec3 e;
  for (int a = 0; a < 3; ++a) e[a] = round_up(std::clamp(granule[a], 1, dims[a]), block[a]);
  for (int a = 0; a < 3; ++a) {
    if (a > 0 && e[a - 1] < dims[a - 1]) break;  // widen an axis only once the previous one is whole
    while (e[a] < dims[a]) {
      glm::ivec3 wider = e;
      wider[a] *= 2;
      if (voxels(wider) * bpv > box_bytes) break;
      e = wider;
    }
  }
  return e;
}

}  // namespace

static core::LevelChainPlan level_chain(const core::Volume& base, int channels, const StreamedPyramidOptions& options) {
  return core::plan_level_chain(base.dims(), base.spacing_um(), base.type(), channels, options.kept_bytes, options.min_side,
                                options.max_levels);
}

StreamedPyramidPlan plan_streamed_pyramid(const core::Volume& base, int channels, const StreamedPyramidOptions& options) {
  const core::LevelChainPlan chain = level_chain(base, channels, options);
  StreamedPyramidPlan plan;
  plan.dims = chain.dims;
  plan.spacing = chain.spacing;
  plan.factors = chain.factors;
  plan.first_kept = chain.first_kept;
  plan.kept_bytes = chain.kept_bytes;
  plan.block = chain.block;
  return plan;
}

core::Result<std::shared_ptr<LevelPyramid>> build_streamed_pyramid(const core::Timepoint& base,
                                                                   const StreamedPyramidOptions& options,
                                                                   const std::function<bool()>& cancelled,
                                                                   StreamedPyramidStats* stats,
                                                                   const std::function<void(const LevelPyramid&)>& on_level) {
  const auto start = std::chrono::steady_clock::now();
  auto pyramid = std::make_shared<LevelPyramid>();
  pyramid->levels.push_back(nullptr);
  if (base.channels.empty() || !base.channels.front()) return pyramid;
  const core::Volume& front = *base.channels.front();
  for (const auto& channel : base.channels) {
    if (!channel || channel->dims() != front.dims() || channel->type() != front.type()) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "a timepoint's channels differ in size or type");
    }
  }
  const StreamedPyramidPlan plan = plan_streamed_pyramid(front, static_cast<int>(base.channels.size()), options);
  pyramid->voxel_um = plan.spacing;
  StreamedPyramidStats local;
  StreamedPyramidStats& st = stats != nullptr ? *stats : local;
  st = StreamedPyramidStats{};
  st.first_kept = plan.first_kept;
  st.kept_bytes = plan.kept_bytes;
  if (plan.first_kept == 0) return pyramid;  // nothing fits the bound: interactive frames draw the base

  const std::size_t bpv = core::bytes_per_voxel(front.type());
  const core::SurveyedSource* survey = core::surveyed_source(front);
  const glm::ivec3 granule = survey != nullptr ? survey->read_granularity() : glm::ivec3(64);
  const glm::ivec3 dims = front.dims();
  const glm::ivec3 edge = box_edges(dims, granule, plan.block, bpv, options.box_bytes);
  const auto kept = static_cast<std::size_t>(plan.first_kept);

  const core::LevelChainPlan chain = level_chain(front, static_cast<int>(base.channels.size()), options);
  std::vector<std::vector<std::shared_ptr<core::Volume>>> channel_levels;
  std::vector<std::byte> storage;  // the base box, reused box after box
  for (const auto& channel : base.channels) {
    core::ChannelLevelBuilder builder(chain, front.type());
    for (int z = 0; z < dims.z; z += edge.z)
      for (int y = 0; y < dims.y; y += edge.y)
        for (int x = 0; x < dims.x; x += edge.x) {
          if (cancelled && cancelled()) {
            return core::make_error(core::ErrorCode::kCancelled, "the pyramid build stopped: its timepoint was dropped");
          }
          const glm::ivec3 origin(x, y, z);
          const glm::ivec3 size = glm::min(edge, dims - origin);
          core::Volume box(size, front.type(), front.spacing_um(), std::move(storage));
          if (auto s = channel->read_box(origin, size, box.bytes()); !s) return s.error();
          ++st.boxes_read;
          st.bytes_read += box.byte_size();
          // Box-averaged down to the kept level: the box starts on a block of every level between.
          st.peak_working_bytes = std::max(st.peak_working_bytes, box.byte_size() + builder.add_box(origin, box));
          storage = box.release_bytes();
        }
    channel_levels.push_back(builder.finish(channel->significant_bits()));
  }
  storage = {};
  // Levels finer than the kept one stay null (over the bound); each coarser one is published.
  for (std::size_t l = 1; l < plan.dims.size(); ++l) {
    if (l > kept && on_level) {
      pyramid->complete = false;
      on_level(*pyramid);
      pyramid->complete = true;
    }
    if (l < kept) {
      pyramid->levels.push_back(nullptr);
      continue;
    }
    auto level = std::make_shared<core::Timepoint>();
    level->index = base.index;
    for (auto& levels : channel_levels) level->channels.push_back(std::move(levels[l]));
    pyramid->levels.push_back(std::move(level));
  }
  st.build_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return pyramid;
}

}  // namespace fluocast::render
