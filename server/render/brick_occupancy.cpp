#include "render/brick_occupancy.hpp"

#include <algorithm>

#include <glm/gtc/type_ptr.hpp>

#include "render/volume_texture_cache.hpp"

namespace fluocast::render {

namespace {
constexpr std::size_t kMaxVolumes = 32;  // cell sets remembered (one per channel volume)
}

BrickOccupancy::BrickOccupancy(double min_empty_share, bool count_skipped_samples) : min_empty_share_(min_empty_share) {
  if (count_skipped_samples) {
    counter_ = gpu::Buffer::create();
    const GLuint zero = 0;
    glNamedBufferStorage(counter_.id(), sizeof(GLuint), &zero, GL_DYNAMIC_STORAGE_BIT);
  }
}

const BrickOccupancy::Cells* BrickOccupancy::cells_of(const std::shared_ptr<const core::Volume>& volume) {
  if (!volume || volume->is_streamed()) return nullptr;
  auto it = cells_.find(volume.get());
  if (it != cells_.end() && it->second.owner.expired()) {  // a dead volume at a reused address
    cells_.erase(it);
    it = cells_.end();
  }
  if (it == cells_.end()) {
    drop_expired();
    if (cells_.size() >= kMaxVolumes) {
      cells_.erase(std::min_element(cells_.begin(), cells_.end(),
                                    [](const auto& a, const auto& b) { return a.second.last_use < b.second.last_use; }));
    }
    Cells cells;
    cells.owner = volume;
    cells.size = occupancy_brick_size(volume->dims());
    cells.min_max = brick_min_max(*volume, cells.size, cells.dims);
    it = cells_.emplace(volume.get(), std::move(cells)).first;
  }
  it->second.last_use = ++clock_;
  return &it->second;
}

void BrickOccupancy::drop_expired() {
  std::erase_if(cells_, [](const auto& entry) { return entry.second.owner.expired(); });
}

bool BrickOccupancy::begin_pass(const FrameSetup& f,
                                const std::array<std::shared_ptr<const core::Volume>, kMaxChannels>& volumes, int first,
                                int count) {
  uploaded_ = false;
  cell_size_ = 0;
  std::array<const Cells*, kMaxChannels> cells{};
  for (int i = first; i < first + count; ++i) {
    cells[static_cast<std::size_t>(i)] = cells_of(volumes[static_cast<std::size_t>(i)]);
    const Cells* c = cells[static_cast<std::size_t>(i)];
    const Cells* c0 = cells[static_cast<std::size_t>(first)];
    if (c == nullptr || c->size != c0->size || c->dims != c0->dims) return false;
  }
  if (count <= 0) return false;
  const Cells& c0 = *cells[static_cast<std::size_t>(first)];
  grid_dims_ = c0.dims;
  const std::size_t n = static_cast<std::size_t>(grid_dims_.x) * grid_dims_.y * grid_dims_.z;
  grid_.assign(n, 0);  // capacity is kept: no allocation in steady state
  for (int i = first; i < first + count; ++i) {
    const GpuChannelTf& tf = f.channel_block[static_cast<std::size_t>(i)];
    const auto& min_max = cells[static_cast<std::size_t>(i)]->min_max;
    for (std::size_t b = 0; b < n; ++b) {
      if (grid_[b] == 0 && !transparent_range(tf, min_max[b * 2], min_max[b * 2 + 1])) grid_[b] = 1;
    }
  }
  cell_size_ = c0.size;
  // The software rule holds only where a cell spans fewer than 2 samples (as VolumeRenderer::cast).
  const float finest_um = std::min(f.spacing.x, std::min(f.spacing.y, f.spacing.z));
  const bool wide_cells = f.step_um > 0.0f && static_cast<float>(cell_size_) * finest_um >= 2.0f * f.step_um;
  pass_min_empty_share_ = wide_cells ? 0.0 : min_empty_share_;
  return true;
}

bool BrickOccupancy::skips(const Brick& brick) const {
  if (cell_size_ <= 0) return false;
  // A sample at voxel coordinate v (texture coordinate x dims) is in cell floor((v - 0.5) / B);
  // the brick's samples have v in [core_lo, core_hi).
  const auto cell_of = [&](int v2, int axis) {  // v2: twice the voxel coordinate (exact halves)
    const int c = static_cast<int>(std::floor((static_cast<double>(v2) * 0.5 - 0.5) / cell_size_));
    return std::clamp(c, 0, grid_dims_[axis] - 1);
  };
  glm::ivec3 lo, hi;
  for (int axis = 0; axis < 3; ++axis) {
    lo[axis] = cell_of(brick.core_lo[axis] * 2, axis);
    hi[axis] = cell_of(brick.core_hi[axis] * 2 - 1, axis);
  }
  std::size_t cells = 0, empty = 0;
  for (int z = lo.z; z <= hi.z; ++z)
    for (int y = lo.y; y <= hi.y; ++y)
      for (int x = lo.x; x <= hi.x; ++x) {
        ++cells;
        empty += grid_[(static_cast<std::size_t>(z) * grid_dims_.y + y) * grid_dims_.x + x] == 0 ? 1 : 0;
      }
  if (empty == 0) return false;
  return static_cast<double>(empty) >= pass_min_empty_share_ * static_cast<double>(cells);
}

void BrickOccupancy::bind(const gpu::ShaderProgram& program, GLuint unit) {
  if (!uploaded_) {
    if (!texture_ || texture_dims_ != grid_dims_) {
      texture_ = gpu::Texture::create(GL_TEXTURE_3D);
      glTextureStorage3D(texture_.id(), 1, GL_R8UI, grid_dims_.x, grid_dims_.y, grid_dims_.z);
      // Integer textures are incomplete (read as 0) with the default linear filters.
      glTextureParameteri(texture_.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTextureParameteri(texture_.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      texture_dims_ = grid_dims_;
    }
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTextureSubImage3D(texture_.id(), 0, 0, 0, 0, grid_dims_.x, grid_dims_.y, grid_dims_.z, GL_RED_INTEGER,
                        GL_UNSIGNED_BYTE, grid_.data());
    uploaded_ = true;
  }
  glBindTextureUnit(unit, texture_.id());
  glBindSampler(unit, 0);
  glProgramUniform1i(program.id(), program.uniform("u_occupancy"), static_cast<GLint>(unit));
  glProgramUniform3iv(program.id(), program.uniform("u_cell_dims"), 1, glm::value_ptr(grid_dims_));
  glProgramUniform1i(program.id(), program.uniform("u_cell_size"), cell_size_);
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
