#include "label/gpu_label_job.hpp"

#include <algorithm>
#include <cstdio>
#include <string>

#include "label/components.hpp"

namespace fluocast::label {
namespace {

constexpr glm::ivec3 kLocalSize{8, 8, 4};  // label/common.glsl
constexpr int kConvergenceWindow = 8;

core::Error gl_error(const std::string& what) {
  return core::make_error(core::ErrorCode::kGpu, what);
}

core::Status check_gl(const char* what) {
  if (const GLenum e = gpu::take_gl_error(); e != 0) {
    return gl_error(std::string(what) + " failed (GL error 0x" + [&] {
      char b[16];
      std::snprintf(b, sizeof b, "%04x", e);
      return std::string(b);
    }() + ")");
  }
  return {};
}

gpu::Texture make_texture_3d(GLenum format, glm::ivec3 d) {
  gpu::Texture t = gpu::Texture::create(GL_TEXTURE_3D);
  glTextureStorage3D(t.id(), 1, format, d.x, d.y, d.z);
  glTextureParameteri(t.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(t.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  return t;
}

void bind_image(GLuint unit, const gpu::Texture& t, GLenum access, GLenum format) {
  glBindImageTexture(unit, t.id(), 0, GL_TRUE, 0, access, format);
}

void barrier() {
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_SHADER_STORAGE_BARRIER_BIT | GL_TEXTURE_FETCH_BARRIER_BIT);
}

void set_grid_uniforms(const gpu::ShaderProgram& p, const ShuffleGrid& grid) {
  const glm::ivec3 d = grid.dims(), b = grid.bits();
  glProgramUniform3i(p.id(), p.uniform("u_dims"), d.x, d.y, d.z);
  glProgramUniform3i(p.id(), p.uniform("u_bits"), b.x, b.y, b.z);
}

core::Result<const gpu::ShaderProgram*> compute_program(gpu::ShaderLibrary& shaders, const char* file,
                                                        std::vector<std::string> defines = {}) {
  gpu::ProgramDesc desc;
  desc.stages = {{GL_COMPUTE_SHADER, file}};
  desc.defines = std::move(defines);
  return shaders.program(desc);
}

}  // namespace

std::uint64_t brainbow_gpu_bytes(glm::ivec3 dims, const BrainbowParams& params) {
  const auto voxels = static_cast<std::uint64_t>(LabelVolume::voxel_count_of(dims));
  std::uint64_t per_voxel = 4 /*intensity*/ + 8 /*IDs x2*/ + 4 /*measure*/ + 4 /*counts*/;
  const bool cell = std::any_of(params.passes.begin(), params.passes.end(),
                                [](const MergePass& p) { return p.measure.kind == MeasureKind::kCell; });
  if (cell) per_voxel += 16;  // RGBA32F gradient
  return voxels * per_voxel;
}

GpuLabelJob::GpuLabelJob(gpu::ShaderLibrary& shaders, ShuffleGrid grid, glm::dvec3 spacing, BrainbowParams params)
    : shaders_(&shaders), grid_(grid), spacing_(spacing), params_(std::move(params)) {
  for (const auto& p : params_.passes) total_ += p.iterations;
}

core::Status GpuLabelJob::allocate(bool need_intensity) {
  const glm::ivec3 d = grid_.dims();
  GLint max_3d = 0;
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max_3d);
  if (d.x > max_3d || d.y > max_3d || d.z > max_3d) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "volume exceeds the GPU's 3D texture size (" + std::to_string(max_3d) + ")");
  }
  const std::size_t voxels = LabelVolume::voxel_count_of(d);
  GLint64 max_ssbo = 0;
  glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &max_ssbo);
  if (static_cast<std::uint64_t>(voxels) * 4 > static_cast<std::uint64_t>(max_ssbo)) {
    return core::make_error(core::ErrorCode::kResourceExhausted, "volume too large for the GPU's size-count buffer");
  }
  if (need_intensity) intensity_ = make_texture_3d(GL_R32F, d);
  ids_[0] = make_texture_3d(GL_R32UI, d);
  ids_[1] = make_texture_3d(GL_R32UI, d);
  measure_ = make_texture_3d(GL_R32F, d);
  counts_ = gpu::Buffer::create();
  glNamedBufferStorage(counts_.id(), static_cast<GLsizeiptr>(voxels * 4), nullptr, GL_DYNAMIC_STORAGE_BIT);
  changed_ = gpu::Buffer::create();
  glNamedBufferStorage(changed_.id(), 4, nullptr, GL_DYNAMIC_STORAGE_BIT | GL_CLIENT_STORAGE_BIT);
  return check_gl("allocating label textures");
}

core::Status GpuLabelJob::dispatch(const gpu::ShaderProgram& program) const {
  const glm::ivec3 d = grid_.dims();
  glUseProgram(program.id());
  glDispatchCompute(static_cast<GLuint>((d.x + kLocalSize.x - 1) / kLocalSize.x),
                    static_cast<GLuint>((d.y + kLocalSize.y - 1) / kLocalSize.y),
                    static_cast<GLuint>((d.z + kLocalSize.z - 1) / kLocalSize.z));
  barrier();
  return {};
}

core::Result<GpuLabelJob> GpuLabelJob::create_brainbow(gpu::ShaderLibrary& shaders, const core::Volume& volume,
                                                       BrainbowParams params) {
  auto intensity = normalized_intensity(volume);
  if (!intensity) return intensity.error();
  return create_brainbow(shaders, *intensity, volume.dims(), volume.spacing_um(), std::move(params));
}

core::Result<GpuLabelJob> GpuLabelJob::create_brainbow(gpu::ShaderLibrary& shaders, std::span<const float> normalized,
                                                       glm::ivec3 dims, glm::dvec3 spacing_um, BrainbowParams params) {
  gpu::detail::check_gl_thread();
  if (auto s = validate(params); !s) return s.error();
  auto grid = ShuffleGrid::create(dims);
  if (!grid) return grid.error();
  if (normalized.size() != LabelVolume::voxel_count_of(dims)) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "intensity size does not match dims");
  }
  GpuLabelJob job(shaders, *grid, spacing_um, std::move(params));
  if (auto s = job.allocate(true); !s) return s.error();
  glTextureSubImage3D(job.intensity_.id(), 0, 0, 0, 0, dims.x, dims.y, dims.z, GL_RED, GL_FLOAT, normalized.data());
  auto init = compute_program(shaders, "label/init_ids.comp.glsl");
  if (!init) return init.error();
  set_grid_uniforms(**init, job.grid_);
  glProgramUniform1f((*init)->id(), (*init)->uniform("u_threshold"), job.params_.foreground_threshold);
  glBindTextureUnit(0, job.intensity_.id());
  bind_image(1, job.ids_[0], GL_WRITE_ONLY, GL_R32UI);
  (void)job.dispatch(**init);
  if (auto s = check_gl("Brainbow initialisation"); !s) return s.error();
  return job;
}

core::Result<GpuLabelJob> GpuLabelJob::create_components(gpu::ShaderLibrary& shaders, const LabelVolume& mask,
                                                         int max_iterations) {
  gpu::detail::check_gl_thread();
  if (auto s = validate(mask); !s) return s.error();
  if (max_iterations < 0) return core::make_error(core::ErrorCode::kInvalidArgument, "max_iterations must be ≥ 0");
  auto grid = ShuffleGrid::create(mask.dims);
  if (!grid) return grid.error();
  const std::size_t voxels = mask.voxel_count();
  const int limit = max_iterations > 0 ? max_iterations
                                       : static_cast<int>(std::min<std::size_t>(voxels + kConvergenceWindow, 1u << 30));
  BrainbowParams params;
  MergePass pass;
  pass.measure.kind = MeasureKind::kConstant;
  pass.iterations = limit;
  params.passes = {pass};
  GpuLabelJob job(shaders, *grid, mask.spacing_um, std::move(params));
  job.components_mode_ = true;
  job.components_limit_ = limit;
  if (auto s = job.allocate(false); !s) return s.error();
  // The mask is uploaded once as R32UI, read by init_ids, and released when create returns.
  gpu::Texture mask_texture = make_texture_3d(GL_R32UI, mask.dims);
  glTextureSubImage3D(mask_texture.id(), 0, 0, 0, 0, mask.dims.x, mask.dims.y, mask.dims.z, GL_RED_INTEGER,
                      GL_UNSIGNED_INT, mask.ids.data());
  auto init = compute_program(shaders, "label/init_ids.comp.glsl", {"FROM_MASK"});
  if (!init) return init.error();
  set_grid_uniforms(**init, job.grid_);
  bind_image(1, job.ids_[0], GL_WRITE_ONLY, GL_R32UI);
  bind_image(2, mask_texture, GL_READ_ONLY, GL_R32UI);
  (void)job.dispatch(**init);
  if (auto s = check_gl("components initialisation"); !s) return s.error();
  return job;
}

core::Status GpuLabelJob::begin_pass() {
  const MergePass& pass = params_.passes[pass_];
  measure_valid_ = false;
  if (pass.measure.kind != MeasureKind::kConstant) {
    std::vector<std::string> defines;
    if (pass.measure.kind == MeasureKind::kCell) {
      if (!gradient_) gradient_ = make_texture_3d(GL_RGBA32F, grid_.dims());
      auto gradient = compute_program(*shaders_, "label/gradient.comp.glsl");
      if (!gradient) return gradient.error();
      set_grid_uniforms(**gradient, grid_);
      glBindTextureUnit(0, intensity_.id());
      bind_image(1, gradient_, GL_WRITE_ONLY, GL_RGBA32F);
      (void)dispatch(**gradient);
      defines.push_back("MEASURE_CELL");
    } else {
      defines.push_back("MEASURE_GRADIENT");
    }
    auto measure = compute_program(*shaders_, "label/measure.comp.glsl", defines);
    if (!measure) return measure.error();
    const auto& m = **measure;
    set_grid_uniforms(m, grid_);
    const auto& c = pass.measure.cell;
    glProgramUniform1f(m.id(), m.uniform("u_sigma"), pass.measure.sigma);
    glProgramUniform1f(m.id(), m.uniform("u_t1"), c.t1);
    glProgramUniform1f(m.id(), m.uniform("u_k1"), c.k1);
    glProgramUniform1f(m.id(), m.uniform("u_k2"), c.k2);
    glProgramUniform1f(m.id(), m.uniform("u_t3"), c.t3);
    glProgramUniform1f(m.id(), m.uniform("u_k3"), c.k3);
    glProgramUniform1f(m.id(), m.uniform("u_k4"), c.k4);
    glBindTextureUnit(0, intensity_.id());
    if (gradient_) bind_image(1, gradient_, GL_READ_ONLY, GL_RGBA32F);
    bind_image(2, measure_, GL_WRITE_ONLY, GL_R32F);
    (void)dispatch(m);
    measure_valid_ = true;
  }
  if (pass.size_limit > 0) {
    if (auto s = mark_large(pass.size_limit); !s) return s;
  }
  since_recount_ = 0;
  pass_ready_ = true;
  return check_gl("Brainbow pass set-up");
}

core::Status GpuLabelJob::mark_large(std::uint64_t size_limit) {
  const std::uint32_t zero = 0;
  glClearNamedBufferData(counts_.id(), GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
  auto count = compute_program(*shaders_, "label/count.comp.glsl");
  if (!count) return count.error();
  set_grid_uniforms(**count, grid_);
  bind_image(0, ids_[current_], GL_READ_ONLY, GL_R32UI);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, counts_.id());
  (void)dispatch(**count);
  auto mark = compute_program(*shaders_, "label/mark.comp.glsl");
  if (!mark) return mark.error();
  set_grid_uniforms(**mark, grid_);
  glProgramUniform1ui((*mark)->id(), (*mark)->uniform("u_size_limit"),
                      static_cast<GLuint>(std::min<std::uint64_t>(size_limit, 0xffffffffu)));
  bind_image(0, ids_[current_], GL_READ_WRITE, GL_R32UI);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, counts_.id());
  return dispatch(**mark);
}

core::Status GpuLabelJob::strip_marks() {
  auto strip = compute_program(*shaders_, "label/mark.comp.glsl", {"STRIP_ONLY"});
  if (!strip) return strip.error();
  set_grid_uniforms(**strip, grid_);
  bind_image(0, ids_[current_], GL_READ_WRITE, GL_R32UI);
  return dispatch(**strip);
}

core::Status GpuLabelJob::merge_once(const MergePass& pass) {
  std::vector<std::string> defines;
  if (pass.measure.kind == MeasureKind::kConstant) defines.push_back("MEASURE_ONE");
  if (components_mode_) defines.push_back("COUNT_CHANGES");
  auto merge = compute_program(*shaders_, "label/merge.comp.glsl", defines);
  if (!merge) return merge.error();
  const auto& m = **merge;
  set_grid_uniforms(m, grid_);
  glProgramUniform1ui(m.id(), m.uniform("u_seed"), params_.seed);
  glProgramUniform1ui(m.id(), m.uniform("u_iteration"), static_cast<GLuint>(done_));
  bind_image(0, ids_[current_], GL_READ_ONLY, GL_R32UI);
  bind_image(1, ids_[1 - current_], GL_WRITE_ONLY, GL_R32UI);
  bind_image(2, measure_, GL_READ_ONLY, GL_R32F);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, changed_.id());
  (void)dispatch(m);
  current_ = 1 - current_;
  return {};
}

JobProgress GpuLabelJob::progress() const {
  JobProgress p;
  p.iterations_done = done_;
  p.iterations_total = total_;
  p.pass = static_cast<int>(std::min(pass_, params_.passes.size() - 1));
  p.finished = pass_ >= params_.passes.size() || converged_;
  if (converged_) p.iterations_total = done_;
  return p;
}

core::Result<JobProgress> GpuLabelJob::step(int max_iterations) {
  gpu::detail::check_gl_thread();
  int budget = std::max(max_iterations, 1);
  while (!converged_ && pass_ < params_.passes.size() && budget > 0) {
    const MergePass& pass = params_.passes[pass_];
    if (pass_iteration_ >= pass.iterations) {
      if (pass.size_limit > 0) {
        if (auto s = strip_marks(); !s) return s.error();
      }
      ++pass_;
      pass_iteration_ = 0;
      pass_ready_ = false;
      continue;
    }
    if (!pass_ready_) {
      if (auto s = begin_pass(); !s) return s.error();
    }
    if (pass.size_limit > 0 && pass.size_recount_interval > 0 && since_recount_ >= pass.size_recount_interval) {
      if (auto s = mark_large(pass.size_limit); !s) return s.error();
      since_recount_ = 0;
    }
    ++since_recount_;
    if (components_mode_ && done_ % kConvergenceWindow == 0) {
      const std::uint32_t zero = 0;
      glClearNamedBufferData(changed_.id(), GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    }
    if (auto s = merge_once(pass); !s) return s.error();
    ++pass_iteration_;
    ++done_;
    --budget;
    if (components_mode_ && done_ % kConvergenceWindow == 0) {
      std::uint32_t changed = 0;
      glGetNamedBufferSubData(changed_.id(), 0, 4, &changed);  // the one sync point of a window
      if (changed == 0) converged_ = true;
    }
  }
  while (pass_ < params_.passes.size() && pass_iteration_ >= params_.passes[pass_].iterations) {
    if (params_.passes[pass_].size_limit > 0) {
      if (auto s = strip_marks(); !s) return s.error();
    }
    ++pass_;
    pass_iteration_ = 0;
    pass_ready_ = false;
  }
  if (auto s = check_gl("Brainbow iteration"); !s) return s.error();
  if (components_mode_ && !converged_ && pass_ >= params_.passes.size()) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "connected components did not converge in " + std::to_string(components_limit_) +
                                " iterations");
  }
  return progress();
}

core::Result<LabelVolume> GpuLabelJob::read_labels() const {
  gpu::detail::check_gl_thread();
  LabelVolume out(grid_.dims(), spacing_);
  glMemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT);
  glGetTextureImage(ids_[current_].id(), 0, GL_RED_INTEGER, GL_UNSIGNED_INT,
                    static_cast<GLsizei>(out.ids.size() * 4), out.ids.data());
  if (auto s = check_gl("reading labels"); !s) return s.error();
  strip_large_marks(out);  // mid-pass reads
  return out;
}

core::Result<std::vector<float>> GpuLabelJob::read_measure() const {
  gpu::detail::check_gl_thread();
  if (!measure_valid_) return std::vector<float>{};
  std::vector<float> out(LabelVolume::voxel_count_of(grid_.dims()));
  glMemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT);
  glGetTextureImage(measure_.id(), 0, GL_RED, GL_FLOAT, static_cast<GLsizei>(out.size() * 4), out.data());
  if (auto s = check_gl("reading the measure"); !s) return s.error();
  return out;
}

core::Result<LabelVolume> gpu_connected_components(gpu::ShaderLibrary& shaders, const LabelVolume& mask,
                                                   int* iterations_used) {
  auto job = GpuLabelJob::create_components(shaders, mask);
  if (!job) return job.error();
  JobProgress p;
  do {
    auto r = job->step(64);
    if (!r) return r.error();
    p = *r;
  } while (!p.finished);
  if (iterations_used != nullptr) *iterations_used = p.iterations_done;
  auto labels = job->read_labels();
  if (!labels) return labels.error();
  return compact_ids(*labels);
}

}  // namespace fluocast::label
