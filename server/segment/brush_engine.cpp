#include "segment/brush_engine.hpp"

#include <algorithm>
#include <array>
#include <string>
#include <utility>

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>

#include "segment/brick_list.hpp"
#include "segment/stroke_raster.hpp"
#include "segment/view_projection.hpp"

namespace fluocast::segment {

namespace {

core::Error gl_failure(const char* what) {
  return core::make_error(core::ErrorCode::kGpu, std::string(what) + " failed (GL error " +
                                                     std::to_string(gpu::take_gl_error()) + ")");
}

glm::vec3 to_vec3(glm::dvec3 v) { return glm::vec3(v); }

void set_nearest(const gpu::Texture& t) {
  glTextureParameteri(t.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(t.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
}

}  // namespace

std::vector<float> pack_channel_tf(const core::ChannelParams& tf, double intensity_scale) {
  const bool boundary_on = !(tf.boundary_low == 0.0f && tf.boundary_high == tf.boundary_max);
  return {
      tf.color.r, tf.color.g, tf.color.b, static_cast<float>(intensity_scale),
      tf.low_threshold, tf.high_threshold, tf.soft_threshold, tf.invert ? 1.0f : 0.0f,
      tf.boundary_low, tf.boundary_high, tf.boundary_max, boundary_on ? 1.0f : 0.0f,
      tf.offset_low, tf.offset_high, tf.gamma, tf.alpha_power,
      tf.luminance, tf.alpha, tf.shading ? tf.shading_strength : 0.0f, tf.shininess,
  };
}

// ---- StrokeJob ----

StrokeJob::StrokeJob(StrokeJob&& other) noexcept
    : engine_(std::exchange(other.engine_, nullptr)),
      mask_(std::exchange(other.mask_, nullptr)),
      type_(other.type_),
      progress_(other.progress_),
      brick_count_(other.brick_count_),
      region_lo_(other.region_lo_),
      region_size_(other.region_size_) {}

StrokeJob& StrokeJob::operator=(StrokeJob&& other) noexcept {
  if (this != &other) {
    release();
    engine_ = std::exchange(other.engine_, nullptr);
    mask_ = std::exchange(other.mask_, nullptr);
    type_ = other.type_;
    progress_ = other.progress_;
    brick_count_ = other.brick_count_;
    region_lo_ = other.region_lo_;
    region_size_ = other.region_size_;
  }
  return *this;
}

StrokeJob::~StrokeJob() { release(); }

void StrokeJob::release() {
  if (engine_ != nullptr) engine_->busy_ = false;
  engine_ = nullptr;
  mask_ = nullptr;
}

void StrokeJob::cancel() {
  release();
  progress_.done = true;
}

core::Result<StrokeProgress> StrokeJob::run(int max_iterations) {
  if (engine_ == nullptr) return core::make_error(core::ErrorCode::kCancelled, "stroke job is no longer active");
  if (max_iterations < 1) return core::make_error(core::ErrorCode::kInvalidArgument, "a slice needs >= 1 iteration");
  const int left = progress_.iterations_total - progress_.iterations_done;
  const int slice = std::min(max_iterations, left);
  for (int i = 0; i < slice; ++i) {
    const bool last = i + 1 == slice;
    const bool read = last && engine_->options_.stop_when_converged;
    const auto counts = engine_->run_iteration(read);
    ++progress_.iterations_done;
    if (read) {
      progress_.last_changed_voxels = counts.changed_voxels;
      progress_.last_bricks_run = counts.bricks_run;
      if (counts.changed_voxels == 0) progress_.converged = true;
    }
  }
  if (GLenum e = gpu::take_gl_error(); e != GL_NO_ERROR) {
    cancel();
    return core::make_error(core::ErrorCode::kGpu, "diffusion pass failed (GL error " + std::to_string(e) + ")");
  }
  if (progress_.converged || progress_.iterations_done >= progress_.iterations_total) progress_.done = true;
  return progress_;
}

core::Result<StrokeResult> StrokeJob::finish(const core::Volume* channel) {
  if (engine_ == nullptr) return core::make_error(core::ErrorCode::kCancelled, "stroke job is no longer active");
  if (!progress_.done) return core::make_error(core::ErrorCode::kInvalidArgument, "stroke job has iterations left");
  if (channel != nullptr && channel->dims() != mask_->frame().dims) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask and channel dimensions differ");
  }
  // Only the listed bricks' box can change (a replacing stroke also clears the rest), so the host
  // mirror, the changed-voxel count and the statistics are updated from that box alone: the cost
  // follows the stroke, not the volume.
  const core::Volume& host = mask_->host_;
  const glm::ivec3 dims = mask_->frame().dims;
  const bool replace = type_ == BrushType::kSelect;
  const MaskSums total_before = mask_->sums_ && (channel == nullptr || mask_->sums_have_intensity_)
                                    ? *mask_->sums_
                                    : sum_mask_region(host, channel, glm::ivec3(0), dims);
  const MaskSums region_before = sum_mask_region(host, channel, region_lo_, region_size_);
  std::vector<std::uint8_t> previous;  // the box before the stroke
  previous.reserve(static_cast<std::size_t>(region_size_.x) * region_size_.y * region_size_.z);
  const auto values = host.as<const std::uint8_t>();
  for (int z = 0; z < region_size_.z; ++z)
    for (int y = 0; y < region_size_.y; ++y) {
      const std::size_t row = host.index(region_lo_.x, region_lo_.y + y, region_lo_.z + z);
      previous.insert(previous.end(), values.begin() + static_cast<std::ptrdiff_t>(row),
                      values.begin() + static_cast<std::ptrdiff_t>(row + static_cast<std::size_t>(region_size_.x)));
    }

  if (auto s = engine_->combine_into(*mask_, type_); !s) {
    cancel();
    return s.error();
  }
  mask_->read_back_region(region_lo_, region_size_, replace);

  const MaskSums region_after = sum_mask_region(host, channel, region_lo_, region_size_);
  std::size_t changed = replace ? total_before.nonzero - region_before.nonzero : 0;  // cleared outside the box
  std::size_t k = 0;
  for (int z = 0; z < region_size_.z; ++z)
    for (int y = 0; y < region_size_.y; ++y) {
      const std::size_t row = host.index(region_lo_.x, region_lo_.y + y, region_lo_.z + z);
      for (int x = 0; x < region_size_.x; ++x, ++k) changed += previous[k] != values[row + static_cast<std::size_t>(x)];
    }

  MaskSums total_after;
  if (replace) {
    total_after = region_after;
  } else if (type_ == BrushType::kErase) {
    total_after = sum_mask_region(host, channel, glm::ivec3(0), dims);  // the bounding box may shrink
  } else {  // append / diffuse only raise values, so the old bounding box stays valid
    total_after.selected = total_before.selected - region_before.selected + region_after.selected;
    total_after.nonzero = total_before.nonzero - region_before.nonzero + region_after.nonzero;
    total_after.value_sum = total_before.value_sum - region_before.value_sum + region_after.value_sum;
    total_after.intensity_sum = total_before.intensity_sum - region_before.intensity_sum + region_after.intensity_sum;
    total_after.lo = glm::min(total_before.lo, region_after.lo);
    total_after.hi = glm::max(total_before.hi, region_after.hi);
  }
  if (channel == nullptr) total_after.intensity_sum = 0.0;  // no mean intensity without a channel
  mask_->sums_ = total_after;
  mask_->sums_have_intensity_ = channel != nullptr;

  StrokeResult result;
  result.iterations = progress_.iterations_done;
  result.converged = progress_.converged;
  result.active_bricks = brick_count_;
  result.stats = stats_from_sums(total_after, mask_->frame().spacing_um);
  result.changed_voxels = changed;
  release();
  return result;
}

// ---- BrushEngine ----

struct BrushEngine::SeedPass {
  const ChannelTexture* channel = nullptr;
  const core::ChannelParams* tf = nullptr;
  const BrushSettings* brush = nullptr;
  const std::vector<ClipPlane>* clip_planes = nullptr;
  const ViewProjection* view = nullptr;  // null: batch growth, no stroke
  bool make_seeds = false;
  bool use_weights = false;
};

BrushEngine::BrushEngine(Programs programs, EngineOptions options) : programs_(programs), options_(options) {}

BrushEngine::~BrushEngine() = default;

core::Result<std::unique_ptr<BrushEngine>> BrushEngine::create(gpu::ShaderLibrary& shaders, EngineOptions options) {
  Programs p;
  auto seed = shaders.program({{{GL_COMPUTE_SHADER, "segment/brush_seed.comp.glsl"}}, {}});
  if (!seed) return seed.error();
  p.seed = *seed;
  std::vector<std::string> diffuse_defines;
  if (options.update == DiffusionUpdate::kInPlace) diffuse_defines.push_back("IN_PLACE 1");
  auto diffuse = shaders.program({{{GL_COMPUTE_SHADER, "segment/diffuse.comp.glsl"}}, diffuse_defines});
  if (!diffuse) return diffuse.error();
  p.diffuse = *diffuse;
  auto erase = shaders.program({{{GL_COMPUTE_SHADER, "segment/erase_combine.comp.glsl"}}, {}});
  if (!erase) return erase.error();
  p.erase = *erase;
  auto select = shaders.program({{{GL_COMPUTE_SHADER, "segment/select_bricks.comp.glsl"}}, {}});
  if (!select) return select.error();
  p.select_bricks = *select;
  auto finalize = shaders.program({{{GL_COMPUTE_SHADER, "segment/select_bricks.comp.glsl"}}, {"FINALIZE 1"}});
  if (!finalize) return finalize.error();
  p.finalize_bricks = *finalize;

  auto engine = std::unique_ptr<BrushEngine>(new BrushEngine(p, options));
  engine->counter_ = gpu::Buffer::create();
  glNamedBufferStorage(engine->counter_.id(), 2 * sizeof(std::uint32_t), nullptr,
                       GL_DYNAMIC_STORAGE_BIT | GL_MAP_READ_BIT);
  engine->tf_block_ = gpu::Buffer::create();
  glNamedBufferStorage(engine->tf_block_.id(), 20 * sizeof(float), nullptr, GL_DYNAMIC_STORAGE_BIT);
  engine->bricks_ = gpu::Buffer::create();
  if (gpu::take_gl_error() != GL_NO_ERROR) return gl_failure("segment engine set-up");
  return engine;
}

core::Status BrushEngine::prepare_scratch(glm::ivec3 dims) {
  if (dims != dims_) {
    for (auto& w : work_) {
      w = gpu::Texture::create(GL_TEXTURE_3D);
      glTextureStorage3D(w.id(), 1, GL_R8, dims.x, dims.y, dims.z);
    }
    stop_ = gpu::Texture::create(GL_TEXTURE_3D);
    glTextureStorage3D(stop_.id(), 1, GL_R16, dims.x, dims.y, dims.z);
    grid_ = brick_grid(dims);
    const auto flag_bytes = static_cast<GLsizeiptr>(sizeof(std::uint32_t)) * grid_.x * grid_.y * grid_.z;
    for (auto& f : brick_flags_) {
      f = gpu::Buffer::create();
      glNamedBufferStorage(f.id(), flag_bytes, nullptr, GL_DYNAMIC_STORAGE_BIT);
    }
    dims_ = dims;
    if (GLenum e = gpu::take_gl_error(); e != GL_NO_ERROR) {
      dims_ = glm::ivec3(0);
      return core::make_error(core::ErrorCode::kResourceExhausted,
                              "not enough GPU memory for the segmentation scratch volumes (GL error " +
                                  std::to_string(e) + ")");
    }
  }
  current_ = 0;
  // Every brick counts as changed before the first iteration.
  const std::uint32_t one = 1;
  flags_before_ = 0;
  glClearNamedBufferData(brick_flags_[0].id(), GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &one);
  return {};
}

void BrushEngine::release_scratch() {
  if (busy_) return;
  for (auto& w : work_) w = gpu::Texture{};
  stop_ = gpu::Texture{};
  for (auto& f : brick_flags_) f = gpu::Buffer{};
  dims_ = glm::ivec3(0);
}

std::size_t BrushEngine::scratch_bytes_per_voxel() { return 2 * 1 + 2; }  // two R8 work masks, R16 g

void BrushEngine::upload_bricks(const std::vector<glm::ivec3>& bricks) {
  brick_count_ = bricks.size();
  region_lo_ = glm::ivec3(0);
  region_size_ = glm::ivec3(0);
  if (bricks.empty()) return;
  glm::ivec3 lo = bricks.front();
  glm::ivec3 hi = bricks.front();
  for (const auto& b : bricks) {
    lo = glm::min(lo, b);
    hi = glm::max(hi, b);
  }
  region_lo_ = lo;
  region_size_ = glm::min(hi + kBrickSize, dims_) - lo;
  std::vector<glm::ivec4> packed;
  packed.reserve(bricks.size());
  for (const auto& b : bricks) packed.emplace_back(b, 0);
  const std::size_t bytes = packed.size() * sizeof(glm::ivec4);
  if (bytes > bricks_capacity_) {
    bricks_ = gpu::Buffer::create();
    glNamedBufferStorage(bricks_.id(), static_cast<GLsizeiptr>(bytes), nullptr, GL_DYNAMIC_STORAGE_BIT);
    bricks_capacity_ = bytes;
    active_ = gpu::Buffer::create();
    glNamedBufferStorage(active_.id(), static_cast<GLsizeiptr>(4 * sizeof(std::uint32_t) + bricks.size() * sizeof(std::uint32_t)),
                         nullptr, GL_DYNAMIC_STORAGE_BIT);
  }
  glNamedBufferSubData(bricks_.id(), 0, static_cast<GLsizeiptr>(bytes), packed.data());
}

void BrushEngine::dispatch_bricks() const {
  if (brick_count_ == 0) return;
  constexpr std::size_t kRow = 65535;  // the minimum GL guarantees per dispatch dimension
  const auto x = static_cast<GLuint>(std::min(brick_count_, kRow));
  const auto y = static_cast<GLuint>((brick_count_ + kRow - 1) / kRow);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, bricks_.id());
  glDispatchCompute(x, y, 1);
}

void BrushEngine::select_unsettled_bricks() {
  const std::uint32_t zeros[4] = {0, 0, 0, 0};
  glClearNamedBufferSubData(active_.id(), GL_R32UI, 0, sizeof(zeros), GL_RED_INTEGER, GL_UNSIGNED_INT, zeros);
  const GLuint select = programs_.select_bricks->id();
  glUseProgram(select);
  glProgramUniform1i(select, programs_.select_bricks->uniform("u_brick_count"), static_cast<GLint>(brick_count_));
  glProgramUniform3i(select, programs_.select_bricks->uniform("u_grid"), grid_.x, grid_.y, grid_.z);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, bricks_.id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, brick_flags_[flags_before_].id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, active_.id());
  glDispatchCompute(static_cast<GLuint>((brick_count_ + 63) / 64), 1, 1);
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
  glUseProgram(programs_.finalize_bricks->id());
  glDispatchCompute(1, 1, 1);
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_COMMAND_BARRIER_BIT);
}

void BrushEngine::run_seed_pass(const SeedPass& pass) {
  const GLuint prog = programs_.seed->id();
  const auto& u = *programs_.seed;
  const VolumeFrame& frame = pass.channel->frame();
  const BrushSettings& brush = *pass.brush;
  glUseProgram(prog);
  const auto tf = pack_channel_tf(*pass.tf, pass.channel->intensity_scale());
  glNamedBufferSubData(tf_block_.id(), 0, static_cast<GLsizeiptr>(tf.size() * sizeof(float)), tf.data());
  glBindBufferBase(GL_UNIFORM_BUFFER, 0, tf_block_.id());

  // texelFetch only; no sampler objects, so no state is left that would change the renderer's sampling.
  glBindTextureUnit(0, pass.channel->id());
  glBindTextureUnit(1, stroke_.id());
  glBindTextureUnit(2, weights_.id());
  glBindImageTexture(0, work_[0].id(), 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R8);
  glBindImageTexture(1, work_[1].id(), 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R8);
  glBindImageTexture(2, stop_.id(), 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R16);

  glProgramUniform1i(prog, u.uniform("u_brick_count"), static_cast<GLint>(brick_count_));
  glProgramUniform3i(prog, u.uniform("u_dims"), frame.dims.x, frame.dims.y, frame.dims.z);
  const glm::vec3 spacing = to_vec3(frame.spacing_um);
  const glm::vec3 extent = to_vec3(frame.dataset_extent_um());
  glProgramUniform3f(prog, u.uniform("u_spacing"), spacing.x, spacing.y, spacing.z);
  glProgramUniform3f(prog, u.uniform("u_extent"), extent.x, extent.y, extent.z);
  glProgramUniform3i(prog, u.uniform("u_offset"), frame.offset.x, frame.offset.y, frame.offset.z);
  glProgramUniform1i(prog, u.uniform("u_use_stroke"), pass.view != nullptr ? 1 : 0);
  glProgramUniform1i(prog, u.uniform("u_make_seeds"), pass.make_seeds ? 1 : 0);
  glProgramUniform1i(prog, u.uniform("u_use_weights"), pass.use_weights ? 1 : 0);
  const bool boundary_on = !(pass.tf->boundary_low == 0.0f && pass.tf->boundary_high == pass.tf->boundary_max);
  glProgramUniform1i(prog, u.uniform("u_need_gradient"), boundary_on || brush.edge_falloff > 0.0 ? 1 : 0);
  if (pass.view != nullptr) {
    const ViewProjection& v = *pass.view;
    const glm::vec3 eye = to_vec3(v.eye());
    const glm::vec3 right = to_vec3(v.right());
    const glm::vec3 up = to_vec3(v.up());
    const glm::vec3 fwd = to_vec3(v.forward());
    const glm::vec2 half = glm::vec2(v.half_view());
    glProgramUniform1i(prog, u.uniform("u_perspective"), v.perspective() ? 1 : 0);
    glProgramUniform3f(prog, u.uniform("u_eye"), eye.x, eye.y, eye.z);
    glProgramUniform3f(prog, u.uniform("u_right"), right.x, right.y, right.z);
    glProgramUniform3f(prog, u.uniform("u_up"), up.x, up.y, up.z);
    glProgramUniform3f(prog, u.uniform("u_forward"), fwd.x, fwd.y, fwd.z);
    glProgramUniform2f(prog, u.uniform("u_half_view"), half.x, half.y);
    glProgramUniform2i(prog, u.uniform("u_viewport"), v.viewport().width, v.viewport().height);
  }
  std::array<glm::vec4, kMaxClipPlanes> planes{};
  const auto& clips = *pass.clip_planes;
  for (std::size_t i = 0; i < clips.size() && i < kMaxClipPlanes; ++i) {
    planes[i] = glm::vec4(to_vec3(clips[i].normal), static_cast<float>(clips[i].offset));
  }
  glProgramUniform4fv(prog, u.uniform("u_clip"), static_cast<GLsizei>(kMaxClipPlanes), &planes[0].x);
  glProgramUniform1i(prog, u.uniform("u_clip_count"), static_cast<GLint>(std::min(clips.size(), kMaxClipPlanes)));
  glProgramUniform1f(prog, u.uniform("u_seed_threshold"), static_cast<float>(brush.seed_threshold));
  glProgramUniform1f(prog, u.uniform("u_value_falloff"), static_cast<float>(brush.value_falloff));
  glProgramUniform1f(prog, u.uniform("u_edge_falloff"), static_cast<float>(brush.edge_falloff));
  glProgramUniform1f(prog, u.uniform("u_edge_threshold"), static_cast<float>(brush.edge_threshold));
  glProgramUniform1i(prog, u.uniform("u_cutoff"), brush.three_sigma_cutoff ? 1 : 0);
  dispatch_bricks();
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_TEXTURE_FETCH_BARRIER_BIT);
  glUseProgram(0);
}

BrushEngine::IterationCounts BrushEngine::run_iteration(bool read_counter) {
  const std::uint32_t zero = 0;
  const bool skip = options_.skip_settled_bricks && brick_count_ > 0;
  if (skip) select_unsettled_bricks();
  const GLuint prog = programs_.diffuse->id();
  const auto& u = *programs_.diffuse;
  glUseProgram(prog);
  glProgramUniform1i(prog, u.uniform("u_brick_count"), static_cast<GLint>(brick_count_));
  glProgramUniform3i(prog, u.uniform("u_dims"), dims_.x, dims_.y, dims_.z);
  glClearNamedBufferData(counter_.id(), GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, counter_.id());
  glClearNamedBufferData(brick_flags_[1 - flags_before_].id(), GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, brick_flags_[1 - flags_before_].id());
  glProgramUniform3i(prog, u.uniform("u_grid"), grid_.x, grid_.y, grid_.z);
  glProgramUniform1i(prog, u.uniform("u_skip_settled"), skip ? 1 : 0);
  if (skip) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, active_.id());
  const bool in_place = options_.update == DiffusionUpdate::kInPlace;
  if (in_place) {
    glBindImageTexture(0, work_[current_].id(), 0, GL_TRUE, 0, GL_READ_WRITE, GL_R8);
  } else {
    glBindImageTexture(0, work_[current_].id(), 0, GL_TRUE, 0, GL_READ_ONLY, GL_R8);
    glBindImageTexture(1, work_[1 - current_].id(), 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R8);
  }
  glBindImageTexture(2, stop_.id(), 0, GL_TRUE, 0, GL_READ_ONLY, GL_R16);
  if (skip) {
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, bricks_.id());
    glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, active_.id());
    glDispatchComputeIndirect(0);
    glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, 0);
  } else {
    dispatch_bricks();
  }
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
  glUseProgram(0);
  flags_before_ = 1 - flags_before_;
  if (!in_place) current_ = 1 - current_;
  if (!read_counter) return IterationCounts{1, 0};
  std::uint32_t counts[2] = {0, 0};
  glGetNamedBufferSubData(counter_.id(), 0, sizeof(counts), counts);
  return IterationCounts{counts[0], counts[1]};
}

core::Status BrushEngine::combine_into(MaskVolume& mask, BrushType type) {
  const glm::ivec3 d = dims_;
  glMemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
  if (type == BrushType::kErase) {
    const GLuint prog = programs_.erase->id();
    const auto& u = *programs_.erase;
    glUseProgram(prog);
    glProgramUniform1i(prog, u.uniform("u_brick_count"), static_cast<GLint>(brick_count_));
    glProgramUniform3i(prog, u.uniform("u_dims"), d.x, d.y, d.z);
    glBindImageTexture(0, mask.texture_id(), 0, GL_TRUE, 0, GL_READ_WRITE, GL_R8);
    glBindImageTexture(1, work_[current_].id(), 0, GL_TRUE, 0, GL_READ_ONLY, GL_R8);
    dispatch_bricks();
    glUseProgram(0);
  } else {
    // Select started from an empty work mask, append/diffuse from a copy of the mask: either way
    // the newest iterate is the whole new mask.
    glCopyImageSubData(work_[current_].id(), GL_TEXTURE_3D, 0, 0, 0, 0, mask.texture_id(), GL_TEXTURE_3D, 0, 0, 0, 0,
                       d.x, d.y, d.z);
  }
  glMemoryBarrier(GL_TEXTURE_UPDATE_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
  if (gpu::take_gl_error() != GL_NO_ERROR) return gl_failure("combining the stroke into the mask");
  return {};
}

namespace {

core::Status check_inputs(const MaskVolume& mask, const ChannelTexture& channel, const core::ChannelParams& tf) {
  if (channel.id() == 0 || mask.texture_id() == 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "channel or mask volume is empty");
  }
  if (mask.frame().dims != channel.frame().dims || mask.frame().offset != channel.frame().offset) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask and channel dimensions differ");
  }
  if (auto s = core::validate(tf); !s) return s;
  return {};
}

}  // namespace

core::Result<StrokeJob> BrushEngine::begin_stroke(MaskVolume& mask, const ChannelTexture& channel,
                                                  const core::ChannelParams& tf, const StrokeRequest& request) {
  if (auto s = check_inputs(mask, channel, tf); !s) return s.error();
  auto raster = rasterize_stroke(request);  // validates the request
  if (!raster) return raster.error();
  if (busy_) return core::make_error(core::ErrorCode::kUnsupported, "another stroke is still running");
  const VolumeFrame& frame = channel.frame();
  const ViewProjection view(request.camera, request.viewport);
  const auto bricks = bricks_under_stroke(frame, view, *raster, request.clip_planes);
  if (auto s = prepare_scratch(frame.dims); !s) return s.error();

  // Work masks start empty (select, erase) or as the current mask (append, diffuse).
  const bool from_mask = request.type == BrushType::kAppend || request.type == BrushType::kDiffuse;
  for (auto& w : work_) {
    if (from_mask) {
      glCopyImageSubData(mask.texture_id(), GL_TEXTURE_3D, 0, 0, 0, 0, w.id(), GL_TEXTURE_3D, 0, 0, 0, 0,
                         frame.dims.x, frame.dims.y, frame.dims.z);
    } else {
      const std::uint8_t zero = 0;
      glClearTexImage(w.id(), 0, GL_RED, GL_UNSIGNED_BYTE, &zero);
    }
  }

  const glm::ivec2 size{request.viewport.width, request.viewport.height};
  if (size != stroke_size_) {
    stroke_ = gpu::Texture::create(GL_TEXTURE_2D);
    glTextureStorage2D(stroke_.id(), 1, GL_R8UI, size.x, size.y);
    set_nearest(stroke_);  // integer textures are incomplete with linear filtering
    stroke_size_ = size;
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage2D(stroke_.id(), 0, 0, 0, size.x, size.y, GL_RED_INTEGER, GL_UNSIGNED_BYTE, raster->cells().data());
  const glm::ivec2 wsize = request.weight_map ? size : glm::ivec2(1);
  if (wsize != weights_size_) {
    weights_ = gpu::Texture::create(GL_TEXTURE_2D);
    glTextureStorage2D(weights_.id(), 1, GL_R32F, wsize.x, wsize.y);
    set_nearest(weights_);
    weights_size_ = wsize;
  }
  const float one = 1.0f;
  glTextureSubImage2D(weights_.id(), 0, 0, 0, wsize.x, wsize.y, GL_RED, GL_FLOAT,
                      request.weight_map ? request.weight_map->weights.data() : &one);

  upload_bricks(bricks);
  SeedPass pass;
  pass.channel = &channel;
  pass.tf = &tf;
  pass.brush = &request.brush;
  pass.clip_planes = &request.clip_planes;
  pass.view = &view;
  pass.make_seeds = request.type != BrushType::kDiffuse;
  pass.use_weights = request.weight_map.has_value();
  run_seed_pass(pass);
  if (gpu::take_gl_error() != GL_NO_ERROR) return gl_failure("stroke seed pass");

  StrokeJob job;
  job.engine_ = this;
  job.mask_ = &mask;
  job.type_ = request.type;
  job.brick_count_ = bricks.size();
  job.region_lo_ = region_lo_;
  job.region_size_ = region_size_;
  job.progress_.iterations_total =
      bricks.empty() ? 0 : effective_iterations(request.brush, raster->max_outer_radius_px(), view, frame);
  job.progress_.done = job.progress_.iterations_total == 0;
  busy_ = true;
  return job;
}

core::Result<StrokeJob> BrushEngine::begin_seed_growth(MaskVolume& mask, const ChannelTexture& channel,
                                                       const core::ChannelParams& tf,
                                                       const SeedGrowthRequest& request) {
  if (auto s = check_inputs(mask, channel, tf); !s) return s.error();
  if (auto s = validate(request.brush); !s) return s.error();
  if (request.seeds.empty()) return core::make_error(core::ErrorCode::kInvalidArgument, "no seed points");
  const VolumeFrame& frame = channel.frame();
  for (const auto& s : request.seeds) {
    if (glm::any(glm::lessThan(s, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(s, frame.dims))) {
      return core::make_error(core::ErrorCode::kInvalidArgument,
                              "seed " + std::to_string(s.x) + "," + std::to_string(s.y) + "," + std::to_string(s.z) +
                                  " lies outside the volume");
    }
  }
  if (request.clip_planes.size() > kMaxClipPlanes) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "at most 6 clip planes");
  }
  if (busy_) return core::make_error(core::ErrorCode::kUnsupported, "another stroke is still running");
  if (auto s = prepare_scratch(frame.dims); !s) return s.error();
  const std::uint8_t zero = 0;
  const std::uint8_t full = 255;
  for (auto& w : work_) {
    glClearTexImage(w.id(), 0, GL_RED, GL_UNSIGNED_BYTE, &zero);
    for (const auto& s : request.seeds) {
      glTextureSubImage3D(w.id(), 0, s.x, s.y, s.z, 1, 1, 1, GL_RED, GL_UNSIGNED_BYTE, &full);
    }
  }
  if (weights_size_ != glm::ivec2(1)) {
    weights_ = gpu::Texture::create(GL_TEXTURE_2D);
    glTextureStorage2D(weights_.id(), 1, GL_R32F, 1, 1);
    set_nearest(weights_);
    weights_size_ = glm::ivec2(1);
  }
  if (!stroke_) {  // bound but unused without a stroke
    stroke_ = gpu::Texture::create(GL_TEXTURE_2D);
    glTextureStorage2D(stroke_.id(), 1, GL_R8UI, 1, 1);
    set_nearest(stroke_);
    stroke_size_ = glm::ivec2(1);
  }
  const auto bricks = bricks_inside_clip(frame, request.clip_planes);
  upload_bricks(bricks);
  SeedPass pass;
  pass.channel = &channel;
  pass.tf = &tf;
  pass.brush = &request.brush;
  pass.clip_planes = &request.clip_planes;
  run_seed_pass(pass);
  if (gpu::take_gl_error() != GL_NO_ERROR) return gl_failure("seed growth set-up");

  StrokeJob job;
  job.engine_ = this;
  job.mask_ = &mask;
  job.type_ = BrushType::kSelect;
  job.brick_count_ = bricks.size();
  job.region_lo_ = region_lo_;
  job.region_size_ = region_size_;
  job.progress_.iterations_total = bricks.empty() ? 0 : request.brush.iterations;
  job.progress_.done = job.progress_.iterations_total == 0;
  busy_ = true;
  return job;
}

}  // namespace fluocast::segment
