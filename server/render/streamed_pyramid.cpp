#include "render/streamed_pyramid.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>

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

StreamedPyramidPlan plan_streamed_pyramid(const core::Volume& base, int channels, const StreamedPyramidOptions& options) {
  StreamedPyramidPlan plan;
  plan.dims.push_back(base.dims());
  plan.spacing.push_back(base.spacing_um());
  plan.factors.push_back(glm::ivec3(1));
  // The same chain as build_pyramid (next_factor, downsample's dims and spacing), without data.
  while (static_cast<int>(plan.dims.size()) < options.max_levels) {
    const glm::ivec3 d = plan.dims.back();
    if (std::max({d.x, d.y, d.z}) <= options.min_side) break;
    const glm::ivec3 f = pyramid_factors(plan.spacing.back(), d);
    if (f == glm::ivec3(1)) break;
    const glm::ivec3 next = (d + f - 1) / f;
    const glm::dvec3 extent = glm::dvec3(d) * plan.spacing.back();
    plan.dims.push_back(next);
    plan.spacing.push_back(extent / glm::dvec3(next));
    plan.factors.push_back(f);
  }
  const std::size_t level_unit = core::bytes_per_voxel(base.type()) * static_cast<std::size_t>(std::max(channels, 1));
  std::size_t suffix = 0;
  for (int l = static_cast<int>(plan.dims.size()) - 1; l >= 1; --l) {
    suffix += voxels(plan.dims[static_cast<std::size_t>(l)]) * level_unit;
    if (suffix > options.kept_bytes) break;
    plan.first_kept = l;
    plan.kept_bytes = suffix;
  }
  for (int l = 1; l <= plan.first_kept; ++l) plan.block *= plan.factors[static_cast<std::size_t>(l)];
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

  auto first = std::make_shared<core::Timepoint>();
  first->index = base.index;
  std::vector<std::byte> storage;  // the base box, reused box after box
  for (const auto& channel : base.channels) {
    auto level = std::make_shared<core::Volume>(plan.dims[kept], front.type(), plan.spacing[kept]);
    level->set_significant_bits(channel->significant_bits());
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
          // Box-average down to the kept level: the box starts on a block of every level between,
          // so each average covers exactly the voxels the in-memory pyramid's does.
          std::size_t working = box.byte_size();
          std::shared_ptr<core::Volume> averaged;
          const core::Volume* current = &box;
          for (std::size_t l = 1; l <= kept; ++l) {
            averaged = downsample(*current, plan.factors[l]);
            working += averaged->byte_size();
            current = averaged.get();
          }
          st.peak_working_bytes = std::max(st.peak_working_bytes, working);
          const glm::ivec3 at = origin / plan.block;
          const glm::ivec3 d = current->dims();
          const std::size_t row = static_cast<std::size_t>(d.x) * bpv;
          for (int zz = 0; zz < d.z; ++zz)
            for (int yy = 0; yy < d.y; ++yy) {
              std::memcpy(level->bytes().data() + level->index(at.x, at.y + yy, at.z + zz) * bpv,
                          current->bytes().data() + current->index(0, yy, zz) * bpv, row);
            }
          averaged.reset();
          storage = box.release_bytes();
        }
    level->compute_range();
    first->channels.push_back(std::move(level));
  }
  storage = {};
  for (std::size_t l = 1; l < kept; ++l) pyramid->levels.push_back(nullptr);  // not kept: over the bound
  pyramid->levels.push_back(std::move(first));
  // Coarser levels from the kept one, in memory, exactly as build_pyramid makes them.
  for (std::size_t l = kept + 1; l < plan.dims.size(); ++l) {
    if (on_level) {
      pyramid->complete = false;
      on_level(*pyramid);
      pyramid->complete = true;
    }
    auto level = std::make_shared<core::Timepoint>();
    level->index = base.index;
    for (const auto& channel : pyramid->levels.back()->channels) {
      level->channels.push_back(downsample(*channel, plan.factors[l]));
    }
    pyramid->levels.push_back(std::move(level));
  }
  st.build_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return pyramid;
}

}  // namespace fluocast::render
