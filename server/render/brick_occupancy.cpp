#include "render/brick_occupancy.hpp"

#include <algorithm>
#include <utility>

#include <glm/gtc/type_ptr.hpp>

#include "render/occupancy_texture.hpp"
#include "render/streamed_brick_ranges.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {

namespace {
constexpr std::size_t kMaxVolumes = 32;  // cell sets remembered (one per channel volume)
}

BrickOccupancy::BrickOccupancy(SkipRule rule, bool count_skipped_samples, std::size_t worker_min_voxels,
                               CellWorkerHooks hooks)
    : rule_(rule), worker_min_voxels_(worker_min_voxels), worker_(kMaxChannels, std::move(hooks)) {
  computed_.reserve(kMaxChannels);
  if (count_skipped_samples) {
    counter_ = gpu::Buffer::create();
    const GLuint zero = 0;
    glNamedBufferStorage(counter_.id(), sizeof(GLuint), &zero, GL_DYNAMIC_STORAGE_BIT);
  }
}

const BrickOccupancy::Cells* BrickOccupancy::cells_of(const std::shared_ptr<const core::Volume>& volume) {
  if (!volume) return nullptr;
  auto it = cells_.find(volume.get());
  if (it != cells_.end() && it->second.owner.expired()) {  // a dead volume at a reused address
    cells_.erase(it);
    it = cells_.end();
  }
  if (it == cells_.end()) {
    drop_expired();
    Cells cells;
    cells.owner = volume;
    // A streamed volume's cells come from its reader's range grid (none without one: its passes
    // skip only whole bricks), of the in-memory channels' size up to 2048x2048x256, so a pass
    // mixing both reads one grid.
    cells.size = volume->is_streamed() ? streamed_cell_size(volume->dims()) : occupancy_brick_size(volume->dims());
    const glm::ivec3 d = (volume->dims() + (cells.size - 1)) / cells.size;
    const bool on_worker = !volume->is_streamed() && volume->voxel_count() >= worker_min_voxels_;
    if (on_worker) {
      // No cells until the worker's arrive (begin_frame); a full worker is asked at a later pass.
      cells.dims = d;
      cells.computing = ++tickets_;
      if (!worker_.submit(CellJob{cells.computing, volume, cells.size})) return nullptr;
    }
    const std::size_t new_bytes = static_cast<std::size_t>(d.x) * d.y * d.z * 2 * sizeof(float);
    // Bounded in bytes too: streamed timepoints hold no voxels, so a store may keep many alive.
    // Cells being computed are kept (at most one computation per volume).
    while (!cells_.empty() && (cells_.size() >= kMaxVolumes || cell_bytes() + new_bytes > kMaxCellBytes)) {
      auto oldest = cells_.end();
      for (auto c = cells_.begin(); c != cells_.end(); ++c) {
        if (c->second.computing == 0 && (oldest == cells_.end() || c->second.last_use < oldest->second.last_use)) oldest = c;
      }
      if (oldest == cells_.end() || oldest->second.last_use > pass_start_) break;  // the pass being begun holds these
      cells_.erase(oldest);
    }
    if (volume->is_streamed()) {
      cells.min_max = streamed_cell_min_max(*volume, cells.size, cells.dims);
    } else if (!on_worker) {
      cells.min_max = brick_min_max(*volume, cells.size, cells.dims);
    }
    cells.revision = ++cells_made_;
    it = cells_.emplace(volume.get(), std::move(cells)).first;
  }
  it->second.last_use = ++clock_;
  return it->second.min_max.empty() ? nullptr : &it->second;
}

void BrickOccupancy::refine(const std::shared_ptr<const core::Volume>& volume, const BrickLayout& layout, int index,
                            const BrickCells& exact) {
  auto it = cells_.find(volume.get());
  if (it == cells_.end() || it->second.owner.expired() || it->second.min_max.empty()) return;
  Cells& c = it->second;
  if (c.refined_core != layout.core_size || c.refined.size() != layout.bricks.size()) {
    c.refined.assign(layout.bricks.size(), 0);  // another layout: its bricks are new to these cells
    c.refined_core = layout.core_size;
  }
  auto& done = c.refined[static_cast<std::size_t>(index)];
  if (done != 0) return;  // a re-upload (evicted from the GPU): its cells are exact already
  done = 1;
  apply_brick_cells(c.min_max, c.dims, c.size, exact);
  c.refined_since = true;
}

void BrickOccupancy::take_computed_cells() {
  computed_.clear();
  worker_.collect(computed_);
  for (CellResult& result : computed_) {
    const auto it = std::find_if(cells_.begin(), cells_.end(),
                                 [&](const auto& entry) { return entry.second.computing == result.ticket; });
    if (it == cells_.end()) continue;  // dropped meanwhile (its volume went away)
    Cells& c = it->second;
    c.computing = 0;
    if (c.owner.expired()) continue;  // cancelled: drop_expired erases it
    if (result.min_max.empty()) {  // cancelled while the volume looked unused: ask again
      cells_.erase(it);
      continue;
    }
    c.min_max = std::move(result.min_max);
    c.dims = result.dims;
    c.revision = ++cells_made_;  // the passes that skipped only whole bricks build their grids now
  }
  computed_.clear();
}

void BrickOccupancy::begin_frame() {
  take_computed_cells();
  const auto now = std::chrono::steady_clock::now();
  for (auto& [key, c] : cells_) {
    if (!c.refined_since) continue;
    const std::chrono::duration<double, std::nano> wait(kRefreshNsPerCell * static_cast<double>(c.min_max.size() / 2));
    if (c.renewed != std::chrono::steady_clock::time_point{} && now - c.renewed < wait) continue;
    c.refined_since = false;
    c.renewed = now;
    c.revision = ++cells_made_;
  }
}

std::size_t BrickOccupancy::cell_bytes() const {
  std::size_t bytes = 0;
  for (const auto& [key, c] : cells_) {
    // Cells being computed count as the bytes they will hold.
    const std::size_t coming = c.computing != 0 ? static_cast<std::size_t>(c.dims.x) * c.dims.y * c.dims.z * 2 : 0;
    bytes += std::max(c.min_max.size(), coming) * sizeof(float);
  }
  return bytes;
}

void BrickOccupancy::drop_expired() {
  std::erase_if(cells_, [](const auto& entry) { return entry.second.owner.expired(); });
}

bool BrickOccupancy::begin_pass(const FrameSetup& f,
                                const std::array<std::shared_ptr<const core::Volume>, kMaxChannels>& volumes, int first,
                                int count) {
  const auto none = [this] {
    pass_ = nullptr;
    return false;
  };
  if (count <= 0) return none();
  std::array<const Cells*, kMaxChannels> cells{};
  OccupancyInputs inputs;
  pass_start_ = clock_;
  // Every channel's cells are asked for first: the worker computes those missing together.
  for (int i = first; i < first + count; ++i) {
    cells[static_cast<std::size_t>(i)] = cells_of(volumes[static_cast<std::size_t>(i)]);
  }
  for (int i = first; i < first + count; ++i) {
    const Cells* c = cells[static_cast<std::size_t>(i)];
    const Cells* c0 = cells[static_cast<std::size_t>(first)];
    if (c == nullptr || c->size != c0->size || c->dims != c0->dims) return none();
    inputs.add(c->revision, f.channel_block[static_cast<std::size_t>(i)]);
  }
  inputs.finest_um = std::min(f.spacing.x, std::min(f.spacing.y, f.spacing.z));
  inputs.step_um = f.step_um;
  pass_ = grids_.find(inputs);  // the camera moved, or nothing the grid depends on changed
  if (pass_ != nullptr) return true;
  pass_ = &grids_.rebuild(inputs);
  const Cells& c0 = *cells[static_cast<std::size_t>(first)];
  reset_occupancy(pass_->grid, c0.dims, c0.size);
  for (int i = first; i < first + count; ++i) {
    mark_visible(pass_->grid, f.channel_block[static_cast<std::size_t>(i)], cells[static_cast<std::size_t>(i)]->min_max);
  }
  fit_cells_to_step(pass_->grid, rule_, inputs.finest_um, f.step_um, scratch_);
  return true;
}

bool BrickOccupancy::skips(const Brick& brick) const {
  if (pass_ == nullptr) return false;
  const OccupancyGrid& grid = pass_->grid;
  const int size = grid.cell_size;
  if (size <= 0) return false;
  // A sample at voxel coordinate v (texture coordinate x dims) is in cell floor((v - 0.5) / B);
  // the brick's samples have v in [core_lo, core_hi).
  const auto cell_of = [&](double v, int axis) {
    return std::clamp(static_cast<int>(std::floor((v - 0.5) / size)), 0, grid.dims[axis] - 1);
  };
  glm::ivec3 lo, hi;
  for (int axis = 0; axis < 3; ++axis) {
    lo[axis] = cell_of(brick.core_lo[axis], axis);
    hi[axis] = cell_of(brick.core_hi[axis] - 1e-3, axis);
  }
  std::size_t cells = 0, empty = 0;
  for (int z = lo.z; z <= hi.z; ++z)
    for (int y = lo.y; y <= hi.y; ++y)
      for (int x = lo.x; x <= hi.x; ++x) {
        ++cells;
        empty += grid.cells[(static_cast<std::size_t>(z) * grid.dims.y + y) * grid.dims.x + x] == 0 ? 1 : 0;
      }
  return worth_skipping(rule_, empty, cells);
}

void BrickOccupancy::bind(const gpu::ShaderProgram& program, GLuint unit) {
  if (pass_ == nullptr) return;  // callers bind only for passes that skip (skips() was true)
  OccupancyCache::bind(*pass_, unit);
  glBindSampler(unit, 0);
  glProgramUniform1i(program.id(), program.uniform("u_occupancy"), static_cast<GLint>(unit));
  glProgramUniform3iv(program.id(), program.uniform("u_cell_dims"), 1, glm::value_ptr(pass_->grid.dims));
  glProgramUniform1i(program.id(), program.uniform("u_cell_size"), pass_->grid.cell_size);
  if (counter_) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, counter_.id());
}

std::uint64_t BrickOccupancy::take_skipped_samples() {
  if (!counter_) return 0;
  GLuint value = 0;
  glGetNamedBufferSubData(counter_.id(), 0, sizeof value, &value);
  const GLuint zero = 0;
  glNamedBufferSubData(counter_.id(), 0, sizeof zero, &zero);
  return value;
}

}  // namespace fluocast::render
