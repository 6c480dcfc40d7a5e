#include "render/brick_renderer.hpp"

#include "render/brick_occupancy.hpp"
#include "render/volume_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include <glm/geometric.hpp>
#include <glm/gtc/type_ptr.hpp>

namespace fluocast::render {

namespace {

constexpr std::size_t kMaxTargets = 4;
constexpr std::size_t kMaxVolumes = 32;  // layouts remembered (one per channel volume)
// After the channels' and masks' units: this brick's label IDs and the label colours.
constexpr GLuint kLabelUnit = kMaxChannels + kMaxMasks;
constexpr GLuint kLabelColorUnit = kLabelUnit + 1;
constexpr GLuint kDestinationUnit = kLabelColorUnit + 1;  // DVR: the layer image being drawn
constexpr GLuint kOccupancyUnit = kDestinationUnit + 1;    // the pass's occupancy grid (skipping)

core::Error gl_failure(const std::string& what, GLenum err) {
  return core::make_error(core::ErrorCode::kGpu, what + " (GL error " + std::to_string(err) + ")");
}

// The camera and box uniforms of ray_setup.glsl.
void set_ray_uniforms(const gpu::ShaderProgram& p, const FrameSetup& f) {
  glProgramUniform2f(p.id(), p.uniform("u_viewport"), static_cast<float>(f.width), static_cast<float>(f.height));
  glProgramUniform1i(p.id(), p.uniform("u_perspective"), f.perspective ? 1 : 0);
  glProgramUniform3fv(p.id(), p.uniform("u_eye"), 1, glm::value_ptr(f.eye));
  glProgramUniform3fv(p.id(), p.uniform("u_right"), 1, glm::value_ptr(f.right));
  glProgramUniform3fv(p.id(), p.uniform("u_up"), 1, glm::value_ptr(f.up));
  glProgramUniform3fv(p.id(), p.uniform("u_forward"), 1, glm::value_ptr(f.forward));
  glProgramUniform2fv(p.id(), p.uniform("u_half_view"), 1, glm::value_ptr(f.half_view));
  glProgramUniform3fv(p.id(), p.uniform("u_box_lo"), 1, glm::value_ptr(f.box_lo));
  glProgramUniform3fv(p.id(), p.uniform("u_box_hi"), 1, glm::value_ptr(f.box_hi));
  glProgramUniform3fv(p.id(), p.uniform("u_extent"), 1, glm::value_ptr(f.extent));
  glProgramUniformMatrix3fv(p.id(), p.uniform("u_clip_from_world"), 1, GL_FALSE, glm::value_ptr(f.clip_from_world));
  glProgramUniform3fv(p.id(), p.uniform("u_clip_lo"), 1, glm::value_ptr(f.clip_lo));
  glProgramUniform3fv(p.id(), p.uniform("u_clip_hi"), 1, glm::value_ptr(f.clip_hi));
}

}  // namespace

BrickRenderer::BrickRenderer(gpu::ShaderLibrary& shaders, BrickRendererOptions options)
    : shaders_(shaders), options_(options), cache_(options.budget_bytes), layers_(options.layer_cache_bytes) {}

BrickRenderer::~BrickRenderer() = default;

core::Result<std::unique_ptr<BrickRenderer>> BrickRenderer::create(gpu::ShaderLibrary& shaders, BrickRendererOptions options) {
  std::unique_ptr<BrickRenderer> r(new BrickRenderer(shaders, options));
  glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &r->max_texture_size_);
  if (options.skip_empty_space) {
    // The whole path's rule (occupancy_grid.hpp); counting tests skip wherever a cell is empty.
    const SkipRule rule =
        skip_rule_for(reinterpret_cast<const char*>(glGetString(GL_RENDERER)), options.count_skipped_samples);
    r->occupancy_ = std::make_unique<BrickOccupancy>(rule, options.count_skipped_samples, options.cells_on_worker_min_voxels,
                                                     CellWorkerHooks{options.cell_worker_gate, options.cell_worker_posted});
    r->cache_.set_exact_cells(true);  // the streamed bricks' cells come from the loader's threads
  }
  r->empty_vao_ = gpu::VertexArray::create();
  r->channel_ubo_ = gpu::Buffer::create();
  glNamedBufferStorage(r->channel_ubo_.id(), sizeof(GpuChannelTf) * kMaxChannels, nullptr, GL_DYNAMIC_STORAGE_BIT);
  r->sampler_ = gpu::Sampler::create();
  glSamplerParameteri(r->sampler_.id(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glSamplerParameteri(r->sampler_.id(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  for (GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R}) {
    glSamplerParameteri(r->sampler_.id(), wrap, GL_CLAMP_TO_EDGE);
  }
  for (bool mip : {false, true}) {
    if (auto p = r->program(mip, false, false); !p) return p.error();
  }
  gpu::ProgramDesc resolve;
  resolve.stages = {{GL_VERTEX_SHADER, "fullscreen.vert.glsl"}, {GL_FRAGMENT_SHADER, "brick_resolve.frag.glsl"}};
  resolve.defines.push_back("MAX_CHANNELS " + std::to_string(kMaxChannels));
  auto resolve_program = shaders.program(resolve);
  if (!resolve_program) return resolve_program.error();
  r->resolve_ = resolve_program.value();
  auto passes = ImagePasses::create(shaders);
  if (!passes) return passes.error();
  r->passes_ = std::move(passes.value());
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) return gl_failure("brick renderer set-up failed", err);
  return r;
}

core::Result<const gpu::ShaderProgram*> BrickRenderer::program(bool mip, bool gradients, bool raw, bool overlays,
                                                               bool labels, bool aux, bool one_channel,
                                                               unsigned tf_bits, bool skip_empty) {
  aux = aux && !raw;
  overlays = overlays && !raw && !aux;
  labels = labels && overlays;
  gradients = gradients || labels || aux;  // MIP + shading shades by the gradient at the maximum (as the whole path)
  if (aux) mip = false;  // the overlay pass is a DVR pass in either mode
  if (raw) {
    one_channel = false;
    tf_bits = 0;
    skip_empty = false;
  }
  const unsigned variant = (mip ? 1u : 0u) | (gradients ? 2u : 0u) | (raw ? 4u : 0u) | (overlays ? 8u : 0u) |
                           (labels ? 16u : 0u) | (aux ? 32u : 0u) | (one_channel ? 64u : 0u) | (tf_bits << 7) |
                           (skip_empty ? 1u << 16 : 0u);
  if (auto found = programs_.find(variant); found != programs_.end()) return found->second;
  gpu::ProgramDesc desc;
  desc.stages = {{GL_VERTEX_SHADER, "fullscreen.vert.glsl"}, {GL_FRAGMENT_SHADER, "brick_raycast.frag.glsl"}};
  desc.defines.push_back("MAX_CHANNELS " + std::to_string(kMaxChannels));
  if (raw) {
    desc.defines.push_back("MODE_RAW_MIP");
  } else {
    if (mip) desc.defines.push_back("MODE_MIP");
    if (aux) desc.defines.push_back("MODE_AUX");
    if (gradients) desc.defines.push_back("GRADIENTS");
    if (overlays) {
      desc.defines.push_back("OVERLAYS");
      desc.defines.push_back("MAX_MASKS " + std::to_string(kMaxMasks));
    }
    if (labels) desc.defines.push_back("LABELS");
    if (one_channel) desc.defines.push_back("ONE_CHANNEL");
    if (tf_bits & kTfPlainWindow) desc.defines.push_back("TF_PLAIN_WINDOW");
    if (tf_bits & kTfNoBoundary) desc.defines.push_back("TF_NO_BOUNDARY");
    if (tf_bits & kTfGammaOne) desc.defines.push_back("TF_GAMMA_ONE");
    if (tf_bits & kTfAlphaPowerOne) desc.defines.push_back("TF_ALPHA_POWER_ONE");
    if (tf_bits & kTfNoShading) desc.defines.push_back("TF_NO_SHADING");
    if (skip_empty) {
      desc.defines.push_back("SKIP_EMPTY");
      if (occupancy_ && occupancy_->counts_skipped_samples()) desc.defines.push_back("COUNT_SKIPS");
    }
  }
  auto p = shaders_.program(desc);
  if (p) programs_[variant] = p.value();
  return p;
}

core::Status BrickRenderer::group_target_of(Targets& t) {
  if (t.group_fb) return {};
  t.group_f32 = gpu::Texture::create(GL_TEXTURE_2D);
  glTextureStorage2D(t.group_f32.id(), 1, GL_RGBA32F, t.width, t.height);
  glTextureParameteri(t.group_f32.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(t.group_f32.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  t.group_fb = gpu::Framebuffer::create();
  glNamedFramebufferTexture(t.group_fb.id(), GL_COLOR_ATTACHMENT0, t.group_f32.id(), 0);
  if (glCheckNamedFramebufferStatus(t.group_fb.id(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    gpu::take_gl_error();
    t.group_fb = {};
    return core::make_error(core::ErrorCode::kGpu, "bricked group target is incomplete");
  }
  return {};
}

bool BrickRenderer::supports(const FrameSetup& f, bool bricked_masks, bool bricked_labels) {
  const bool masked = std::any_of(f.mask_slot.begin(), f.mask_slot.end(), [](int slot) { return slot >= 0; });
  if (masked && !bricked_masks) return false;
  // Labels: host IDs in bricks; a MIP colormap of a labelled channel stays with the whole path.
  return f.label_block < 0 || (bricked_labels && !(f.mip && f.colormap != 0));
}

bool BrickRenderer::wants(const core::Timepoint& timepoint) const {
  if (timepoint.channels.empty() || !timepoint.channels.front()) return false;
  if (options_.forced_core > 0) return true;
  const core::Volume& v = *timepoint.channels.front();
  if (v.is_streamed()) return true;
  return needs_bricking(v.dims(), core::bytes_per_voxel(v.type()), static_cast<int>(timepoint.channels.size()),
                        max_texture_size_, options_.budget_bytes);
}

core::Result<BrickRenderer::Targets*> BrickRenderer::targets_for(int width, int height) {
  for (auto it = targets_.begin(); it != targets_.end(); ++it) {
    if (it->width == width && it->height == height) {
      targets_.splice(targets_.begin(), targets_, it);
      return &targets_.front();
    }
  }
  if (targets_.size() >= kMaxTargets) {
    if (last_targets_ == &targets_.back()) last_targets_ = nullptr;
    targets_.pop_back();
  }
  Targets t;
  t.width = width;
  t.height = height;
  const auto make = [&](gpu::Texture& texture, gpu::Framebuffer& fb, GLenum format) {
    texture = gpu::Texture::create(GL_TEXTURE_2D);
    glTextureStorage2D(texture.id(), 1, format, width, height);
    glTextureParameteri(texture.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(texture.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    fb = gpu::Framebuffer::create();
    glNamedFramebufferTexture(fb.id(), GL_COLOR_ATTACHMENT0, texture.id(), 0);
    return glCheckNamedFramebufferStatus(fb.id(), GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  };
  const auto attach_depth = [&] {
    t.scratch_depth = gpu::Texture::create(GL_TEXTURE_2D);
    glTextureStorage2D(t.scratch_depth.id(), 1, GL_DEPTH_COMPONENT32F, width, height);
    glNamedFramebufferTexture(t.scratch_fb.id(), GL_DEPTH_ATTACHMENT, t.scratch_depth.id(), 0);
    return glCheckNamedFramebufferStatus(t.scratch_fb.id(), GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  };
  if (!make(t.view_f32, t.view_fb, GL_RGBA32F) || !make(t.scratch_f32, t.scratch_fb, GL_RGBA32F) || !attach_depth() ||
      !make(t.color_u8, t.output_fb, GL_RGBA8)) {
    gpu::take_gl_error();
    return core::make_error(core::ErrorCode::kGpu, "bricked render targets are incomplete");
  }
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) return gl_failure("allocating render targets failed", err);
  targets_.push_front(std::move(t));
  return &targets_.front();
}

BrickRenderer::VolumeBricks& BrickRenderer::bricks_of(const std::shared_ptr<const core::Volume>& volume) {
  auto it = volumes_.find(volume.get());
  if (it != volumes_.end() && it->second.owner.expired()) {
    volumes_.erase(it);
    it = volumes_.end();
  }
  if (it == volumes_.end()) {
    if (volumes_.size() >= kMaxVolumes) {
      auto oldest = std::min_element(volumes_.begin(), volumes_.end(),
                                     [](const auto& a, const auto& b) { return a.second.last_use < b.second.last_use; });
      volumes_.erase(oldest);
    }
    VolumeBricks vb;
    vb.owner = volume;
    // A streamed volume's bricks are read into host memory too: they must fit the host budget
    // as well (and stay modest without any budget).
    std::size_t budget = options_.budget_bytes;
    if (volume->is_streamed()) {
      constexpr std::size_t kStreamedBrickBudget = std::size_t{64} << 20;  // bricks <= 16 MiB
      const std::size_t host = cache_.host_budget_bytes() > 0 ? cache_.host_budget_bytes() : kStreamedBrickBudget;
      budget = budget > 0 ? std::min(budget, host) : std::min(host, kStreamedBrickBudget * 4);
    }
    const int core = choose_brick_core(volume->dims(), core::bytes_per_voxel(volume->type()), max_texture_size_, budget,
                                       options_.forced_core);
    vb.layout = make_brick_layout(volume->dims(), core);
    vb.ranges = brick_value_ranges(*volume, vb.layout);
    it = volumes_.emplace(volume.get(), std::move(vb)).first;
  }
  it->second.last_use = ++clock_;
  return it->second;
}

const std::vector<float>& BrickRenderer::mask_ranges(const std::shared_ptr<const core::Volume>& mask,
                                                     const BrickLayout& layout) {
  auto it = masks_.find(mask.get());
  if (it != masks_.end() && (it->second.owner.expired() || it->second.core_size != layout.core_size)) {
    masks_.erase(it);
    it = masks_.end();
  }
  if (it == masks_.end()) {
    // Masks are replaced on every change: drop the ones that are gone, bound the rest.
    for (auto m = masks_.begin(); m != masks_.end();) m = m->second.owner.expired() ? masks_.erase(m) : std::next(m);
    if (masks_.size() >= kMaxVolumes) {
      auto oldest = std::min_element(masks_.begin(), masks_.end(),
                                     [](const auto& a, const auto& b) { return a.second.last_use < b.second.last_use; });
      masks_.erase(oldest);
    }
    MaskBricks mb;
    mb.owner = mask;
    mb.core_size = layout.core_size;
    mb.ranges = brick_value_ranges(*mask, layout);
    it = masks_.emplace(mask.get(), std::move(mb)).first;
  }
  it->second.last_use = ++clock_;
  return it->second.ranges;
}

const std::vector<std::uint8_t>& BrickRenderer::label_occupancy(const std::shared_ptr<const HostLabelIds>& ids,
                                                                const BrickLayout& layout) {
  auto it = label_sets_.find(ids.get());
  if (it != label_sets_.end() && (it->second.owner.expired() || it->second.core_size != layout.core_size)) {
    label_sets_.erase(it);
    it = label_sets_.end();
  }
  if (it == label_sets_.end()) {
    std::erase_if(label_sets_, [](const auto& entry) { return entry.second.owner.expired(); });
    if (label_sets_.size() >= kMaxVolumes) {
      auto oldest = std::min_element(label_sets_.begin(), label_sets_.end(),
                                     [](const auto& a, const auto& b) { return a.second.last_use < b.second.last_use; });
      label_sets_.erase(oldest);
    }
    LabelBrickSet set;
    set.owner = ids;
    set.core_size = layout.core_size;
    set.occupied = label_brick_occupancy(*ids, layout);
    it = label_sets_.emplace(ids.get(), std::move(set)).first;
  }
  it->second.last_use = ++clock_;
  return it->second.occupied;
}

bool BrickRenderer::screen_rect(const FrameSetup& f, const Brick& b, glm::ivec4& rect) const {
  const glm::vec3 dims(f.dims);
  const glm::vec3 lo = (glm::vec3(b.core_lo) / dims - 0.5f) * f.extent;
  const glm::vec3 hi = (glm::vec3(b.core_hi) / dims - 0.5f) * f.extent;
  glm::vec2 min_px(3.0e38f), max_px(-3.0e38f);
  for (int corner = 0; corner < 8; ++corner) {
    const glm::vec3 p((corner & 1) ? hi.x : lo.x, (corner & 2) ? hi.y : lo.y, (corner & 4) ? hi.z : lo.z);
    const glm::vec3 v = p - f.eye;
    glm::vec2 ndc;
    if (f.perspective) {
      const float depth = glm::dot(v, f.forward);
      if (depth <= 1e-4f) {  // a corner at or behind the eye: the brick may cover the whole view
        rect = {0, 0, f.width, f.height};
        return true;
      }
      ndc = glm::vec2(glm::dot(v, f.right), glm::dot(v, f.up)) / (depth * f.half_view);
    } else {
      ndc = glm::vec2(glm::dot(v, f.right), glm::dot(v, f.up)) / f.half_view;
    }
    const glm::vec2 px = (ndc * 0.5f + 0.5f) * glm::vec2(f.width, f.height);
    min_px = glm::min(min_px, px);
    max_px = glm::max(max_px, px);
  }
  const int x0 = std::max(0, static_cast<int>(std::floor(min_px.x)) - 1);
  const int y0 = std::max(0, static_cast<int>(std::floor(min_px.y)) - 1);
  const int x1 = std::min(f.width, static_cast<int>(std::ceil(max_px.x)) + 1);
  const int y1 = std::min(f.height, static_cast<int>(std::ceil(max_px.y)) + 1);
  if (x1 <= x0 || y1 <= y0) return false;
  rect = {x0, y0, x1 - x0, y1 - y0};
  return true;
}

core::Status BrickRenderer::draw_bricks(const gpu::ShaderProgram& rp, const FrameSetup& f, const core::Timepoint&,
                                        int first, int count, bool cull, bool overlays, bool read_destination) {
  const BrickLayout& layout = block_bricks_[static_cast<std::size_t>(first)]->layout;
  const bool label_pass = overlays && frame_labels_ && f.label_block >= first && f.label_block < first + count;
  // Whether brick `index` is drawn: not empty under the TF (or its range still unknown), on screen.
  const auto drawn = [&](int index, glm::ivec4& rect) {
    // The labelled channel draws nothing where no label is: a brick without one is empty for it.
    const bool label_here = label_pass && (*frame_label_occupied_)[static_cast<std::size_t>(index)] != 0;
    if (cull) {
      bool empty = true;
      for (int i = first; i < first + count && empty; ++i) {
        if (label_pass && i == f.label_block && !label_here) continue;
        const auto& ranges = block_bricks_[static_cast<std::size_t>(i)]->ranges;
        empty = transparent_range(f.channel_block[static_cast<std::size_t>(i)], ranges[static_cast<std::size_t>(index) * 2],
                                  ranges[static_cast<std::size_t>(index) * 2 + 1]);
      }
      if (empty) return false;
    }
    return screen_rect(f, layout.bricks[static_cast<std::size_t>(index)], rect);
  };
  // Streamed channels: the loader reads this pass's bricks ahead, in drawing order.
  if (cache_.loading()) {
    cache_.plan_begin(BrickCache::PlanKind::kDraw);
    glm::ivec4 rect;
    for (int index : order_) {
      if (!drawn(index, rect)) continue;
      for (int i = first; i < first + count; ++i) cache_.plan_add(block_volumes_[static_cast<std::size_t>(i)], layout, index);
    }
    cache_.plan_end();
  }
  int drawn_in_pass = 0;
  const gpu::ShaderProgram* current = &rp;
  const gpu::ShaderProgram* skip_program = occupancy_ ? occupancy_->pass_program() : nullptr;
  for (int index : order_) {
    const Brick& brick = layout.bricks[static_cast<std::size_t>(index)];
    const bool label_here = label_pass && (*frame_label_occupied_)[static_cast<std::size_t>(index)] != 0;
    glm::ivec4 rect;
    if (!drawn(index, rect)) {
      ++frame_stats_.bricks_culled;
      continue;
    }
    // Bricks with empty cells inside use the pass's skipping variant (same uniforms).
    const bool skip = skip_program != nullptr && occupancy_->skips(brick);
    const gpu::ShaderProgram& bp = skip ? *skip_program : rp;
    if (&bp != current) {
      glUseProgram(bp.id());
      current = &bp;
    }
    if (skip) ++frame_stats_.skipping_passes;
    cache_.next_brick();
    for (int i = first; i < first + count; ++i) {
      // A streamed channel learns this brick's range when it is read (unknown until then).
      float* read_range = block_volumes_[static_cast<std::size_t>(i)]->is_streamed()
                              ? &block_bricks_[static_cast<std::size_t>(i)]->ranges[static_cast<std::size_t>(index) * 2]
                              : nullptr;
      // Its host bytes, when uploaded now, make the cells over it exact (the grid's reach past them).
      auto* uploaded = read_range != nullptr && occupancy_ ? &uploaded_cells_ : nullptr;
      auto texture = cache_.acquire(block_volumes_[static_cast<std::size_t>(i)], layout, index, read_range, uploaded);
      if (!texture) return texture.error();
      if (uploaded_cells_) {
        occupancy_->refine(block_volumes_[static_cast<std::size_t>(i)], layout, index, *uploaded_cells_);
        uploaded_cells_.reset();
      }
      glBindTextureUnit(static_cast<GLuint>(i), texture.value());
      glBindSampler(static_cast<GLuint>(i), sampler_.id());
    }
    if (overlays && f.overlays) {
      // The selection tint: the mask's brick with the same layout (same texture coordinates), or
      // no slot where that brick holds no selected voxel (it would sample 0 everywhere).
      GLint slots[kMaxChannels];
      for (int i = 0; i < kMaxChannels; ++i) slots[i] = -1;
      for (int i = first; i < first + count; ++i) {
        const int slot = static_cast<std::size_t>(i) < f.mask_slot.size() ? f.mask_slot[static_cast<std::size_t>(i)] : -1;
        if (slot < 0 || !slot_masks_[static_cast<std::size_t>(slot)]) continue;
        const auto& ranges = *slot_ranges_[static_cast<std::size_t>(slot)];
        if (!(ranges[static_cast<std::size_t>(index) * 2 + 1] > 0.0f)) continue;
        auto texture = cache_.acquire(slot_masks_[static_cast<std::size_t>(slot)], layout, index);
        if (!texture) return texture.error();
        const auto unit = static_cast<GLuint>(kMaxChannels + slot);
        glBindTextureUnit(unit, texture.value());
        glBindSampler(unit, sampler_.id());
        slots[i] = slot;
      }
      glProgramUniform1iv(bp.id(), bp.uniform("u_mask_slot"), kMaxChannels, slots);
    }
    if (label_pass) {
      if (label_here) {
        auto texture = cache_.acquire_labels(frame_labels_, layout, index);
        if (!texture) return texture.error();
        glBindTextureUnit(kLabelUnit, texture.value());
        glBindSampler(kLabelUnit, 0);
        ++frame_stats_.label_bricks_sampled;
      } else {
        ++frame_stats_.label_bricks_skipped;
      }
      glProgramUniform1i(bp.id(), bp.uniform("u_label_present"), label_here ? 1 : 0);
    }
    const glm::vec3 core_lo(brick.core_lo), core_hi(brick.core_hi), tex_lo(brick.tex_lo), tex_size(brick.tex_size());
    glProgramUniform3fv(bp.id(), bp.uniform("u_core_lo"), 1, glm::value_ptr(core_lo));
    glProgramUniform3fv(bp.id(), bp.uniform("u_core_hi"), 1, glm::value_ptr(core_hi));
    glProgramUniform3fv(bp.id(), bp.uniform("u_tex_lo"), 1, glm::value_ptr(tex_lo));
    glProgramUniform3fv(bp.id(), bp.uniform("u_tex_size"), 1, glm::value_ptr(tex_size));
    glScissor(rect.x, rect.y, rect.z, rect.w);
    // The shader reads what the bricks drawn before wrote (each draw writes a pixel once).
    if (read_destination && drawn_in_pass > 0) glTextureBarrier();
    glDrawArrays(GL_TRIANGLES, 0, 3);
    ++drawn_in_pass;
    ++frame_stats_.bricks_drawn;
  }
  return {};
}

void BrickRenderer::set_cast_uniforms(const gpu::ShaderProgram& rp, const FrameSetup& f) {
  static constexpr GLint kUnits[kMaxChannels] = {0, 1, 2, 3, 4, 5, 6, 7};
  glProgramUniform1iv(rp.id(), rp.uniform("u_volumes"), kMaxChannels, kUnits);
  set_ray_uniforms(rp, f);
  glProgramUniform1f(rp.id(), rp.uniform("u_step"), f.step_um);
  glProgramUniform1f(rp.id(), rp.uniform("u_step_ratio"), f.step_ratio);
  glProgramUniform1i(rp.id(), rp.uniform("u_max_steps"), f.max_steps);
  glProgramUniform3fv(rp.id(), rp.uniform("u_spacing"), 1, glm::value_ptr(f.spacing));
  glProgramUniform3fv(rp.id(), rp.uniform("u_background"), 1, glm::value_ptr(f.background));
  glProgramUniform1f(rp.id(), rp.uniform("u_depth_cue"), f.depth_cue);
  glProgramUniform2fv(rp.id(), rp.uniform("u_depth_range"), 1, glm::value_ptr(f.depth_range));
  const glm::vec3 dims(f.dims);
  glProgramUniform3fv(rp.id(), rp.uniform("u_dims"), 1, glm::value_ptr(dims));
}

void BrickRenderer::forget(std::uint64_t key) {
  layers_.forget(key);
  if (key == last_key_ && last_view_image_ != 0) last_targets_ = nullptr;  // its view image may be gone
}

core::Status BrickRenderer::draw(const FrameSetup& f, const std::shared_ptr<const core::Timepoint>& timepoint,
                                 const std::vector<std::shared_ptr<const core::Volume>>& masks, const BrickLabels& labels,
                                 std::uint64_t key, int view) {
  counts_ = {};
  // The views of one tiled frame share a frame number: trimming never drops an earlier view's layers.
  if (view == 0) {
    ++frame_number_;
    if (occupancy_) occupancy_->begin_frame();  // cells refined by the last frame's reads
  }
  last_targets_ = nullptr;
  last_view_image_ = 0;
  last_key_ = key;
  auto targets = targets_for(f.width, f.height);
  if (!targets) return targets.error();
  const bool raw = f.raw_channel >= 0;
  const int cast = raw ? 1 : static_cast<int>(f.cast_channels.size());
  cache_.drop_expired();
  for (int i = 0; i < cast; ++i) {
    const int channel = raw ? f.raw_channel : f.cast_channels[static_cast<std::size_t>(i)];
    block_volumes_[static_cast<std::size_t>(i)] = timepoint->channels[static_cast<std::size_t>(channel)];
    block_bricks_[static_cast<std::size_t>(i)] = &bricks_of(block_volumes_[static_cast<std::size_t>(i)]);
  }
  // The labelled channel's IDs, when they fit its layout (else the frame is drawn without labels,
  // as the whole path does without label textures).
  frame_labels_.reset();
  frame_label_occupied_ = nullptr;
  if (!raw && f.overlays && f.label_block >= 0 && f.label_block < cast && labels.ids && labels.colors != 0) {
    const BrickLayout& layout = block_bricks_[static_cast<std::size_t>(f.label_block)]->layout;
    if (labels.ids->dims() == layout.dims) {
      frame_labels_ = labels.ids;
      frame_label_occupied_ = &label_occupancy(labels.ids, layout);
    }
  }
  const bool labelled = frame_labels_ != nullptr;
  ++frame_stats_.bricked_frames;
  for (auto& m : slot_masks_) m.reset();
  if (f.overlays && !raw && cast > 0) {
    const BrickLayout& layout = block_bricks_[0]->layout;
    for (std::size_t slot = 0; slot < f.mask_channels.size(); ++slot) {
      const auto channel = static_cast<std::size_t>(f.mask_channels[slot]);
      if (channel >= masks.size() || !masks[channel] || masks[channel]->dims() != layout.dims ||
          masks[channel]->type() != core::DataType::kU8) {
        continue;  // a mask that does not fit the channel is drawn untinted
      }
      slot_masks_[slot] = masks[channel];
      slot_ranges_[slot] = &mask_ranges(masks[channel], layout);
    }
  }

  glViewport(0, 0, f.width, f.height);
  glDisable(GL_DEPTH_TEST);
  glBindVertexArray(empty_vao_.id());
  if (cast > 0 && !raw) {
    glNamedBufferSubData(channel_ubo_.id(), 0, static_cast<GLsizeiptr>(sizeof(GpuChannelTf) * cast), f.channel_block.data());
  }
  glBindBufferBase(GL_UNIFORM_BUFFER, 0, channel_ubo_.id());
  static constexpr GLfloat kClear[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  // The overlay pass (SPEC §4): all cast channels in one DVR pass, as the whole path's.
  const bool aux = !raw && cast > 0 && f.needs_aux();
  const gpu::ShaderProgram* aux_program = nullptr;
  if (aux) {
    auto p = program(false, true, false, false, false, true);
    if (!p) return p.error();
    aux_program = p.value();
    set_cast_uniforms(*aux_program, f);
  }
  const glm::vec3 dims(f.dims);
  // This frame's uniforms of a ray-cast variant, set once per frame for each variant a pass uses.
  configured_.clear();
  const auto configure = [&](const gpu::ShaderProgram& rp) {
    set_cast_uniforms(rp, f);
    if (f.overlays && !raw) {
      static constexpr GLint kMaskUnits[kMaxMasks] = {kMaxChannels, kMaxChannels + 1, kMaxChannels + 2, kMaxChannels + 3};
      GLfloat tints[kMaxChannels * 3] = {};
      for (std::size_t i = 0; i < f.mask_tint.size(); ++i) {
        for (int k = 0; k < 3; ++k) tints[i * 3 + static_cast<std::size_t>(k)] = f.mask_tint[i][k];
      }
      glProgramUniform1iv(rp.id(), rp.uniform("u_masks"), kMaxMasks, kMaskUnits);
      glProgramUniform3fv(rp.id(), rp.uniform("u_mask_tint"), kMaxChannels, tints);
    }
    if (labelled) {
      glBindTextureUnit(kLabelColorUnit, labels.colors);
      glBindSampler(kLabelColorUnit, 0);
      glProgramUniform1i(rp.id(), rp.uniform("u_labels"), static_cast<GLint>(kLabelUnit));
      glProgramUniform1i(rp.id(), rp.uniform("u_label_colors"), static_cast<GLint>(kLabelColorUnit));
      glProgramUniform1i(rp.id(), rp.uniform("u_label_channel"), f.label_block);
      glProgramUniform1ui(rp.id(), rp.uniform("u_label_highlight"), f.label_highlight);
      glProgramUniform1i(rp.id(), rp.uniform("u_label_mip_shaded"), f.label_mip_shaded ? 1 : 0);
      glProgramUniform1f(rp.id(), rp.uniform("u_label_dimming"), kLabelDimming);
    }
  };
  // The variant for block channels [first, first + count): one channel, TF specializations.
  const auto pass_program = [&](int first, int count, bool skip = false) -> core::Result<const gpu::ShaderProgram*> {
    const unsigned tf_bits = raw ? 0u : tf_specializations(f.channel_block.data() + first, count);
    auto p = program(f.mip, f.gradients, raw, f.overlays, labelled, false, count == 1, tf_bits, skip);
    if (!p) return p;
    if (std::find(configured_.begin(), configured_.end(), p.value()) == configured_.end()) {
      configure(*p.value());
      configured_.push_back(p.value());
    }
    return p;
  };

  // Visibility order of the bricks for this camera (eye and view direction in voxel units).
  if (cast > 0) {
    const BrickLayout& layout = block_bricks_[0]->layout;
    order_.resize(layout.bricks.size());
    std::iota(order_.begin(), order_.end(), 0);
    const glm::vec3 eye_voxel = (f.eye / f.extent + 0.5f) * dims;
    sort_front_to_back(layout, f.perspective, eye_voxel, f.forward * f.spacing, order_);
  }

  Targets& t = **targets;
  const gpu::ShaderProgram& resolve = *resolve_;
  glProgramUniform1i(resolve.id(), resolve.uniform("u_image"), 0);
  // A colormap colours only rays that meet the box: the resolve pass has the rays too.
  if (f.mip && f.colormap != 0) set_ray_uniforms(resolve, f);
  // Resolves a layer image into `destination` with the current blend state; `layer_form`: into
  // the whole path's MIP layer image, untoned (brick_resolve.frag.glsl).
  const auto resolve_image = [&](GLuint image, bool mip, int channel, glm::vec2 tone, bool label, GLuint destination,
                                 bool layer_form = false) {
    glDisable(GL_SCISSOR_TEST);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, destination);
    glUseProgram(resolve.id());
    glBindTextureUnit(0, image);
    glBindSampler(0, 0);
    glProgramUniform1i(resolve.id(), resolve.uniform("u_mip"), mip ? 1 : 0);
    glProgramUniform1i(resolve.id(), resolve.uniform("u_channel"), channel);
    glProgramUniform1i(resolve.id(), resolve.uniform("u_colormap"), f.colormap);
    glProgramUniform2fv(resolve.id(), resolve.uniform("u_layer_tone"), 1, glm::value_ptr(tone));
    glProgramUniform1i(resolve.id(), resolve.uniform("u_layer_form"), layer_form ? 1 : 0);
    // MIP with a selection: the scratch image holds max(t·u) in .g (SPEC §6 tint, as raycast.frag.glsl).
    const std::size_t block = static_cast<std::size_t>(channel);
    const int slot = f.overlays && block < f.mask_slot.size() ? f.mask_slot[block] : -1;
    const bool tinted = mip && slot >= 0 && slot_masks_[static_cast<std::size_t>(slot)] != nullptr;
    glProgramUniform1i(resolve.id(), resolve.uniform("u_tinted"), tinted ? 1 : 0);
    const glm::vec3 tint = tinted ? f.mask_tint[block] : glm::vec3(0.0f);
    glProgramUniform3fv(resolve.id(), resolve.uniform("u_tint"), 1, glm::value_ptr(tint));
    glProgramUniform1i(resolve.id(), resolve.uniform("u_label"), label ? 1 : 0);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  };
  // A whole image (a DVR layer's, a MIP layer's whole image, a group's) through its tone into
  // `destination` with the current blend state: the whole path's compose pass where the tone
  // equalizes (or a colormap is applied to a layer's whole image), else the resolve pass's tone.
  const auto tone_image = [&](GLuint image, glm::vec3 tone, GLuint destination, int colormap = 0) -> core::Status {
    if (tone.z == 0.0f && colormap == 0) {
      resolve_image(image, false, 0, glm::vec2(tone.x, tone.y), false, destination);
      return {};
    }
    glDisable(GL_SCISSOR_TEST);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, destination);
    auto program = passes_.program(ImagePasses::Pass::kCompose, tone);
    if (!program) return program.error();
    return passes_.draw(image, t.width, t.height, tone, *program.value(), t.pyramid, colormap);
  };
  const auto mix_blend = [&](bool depth_mip, core::ChannelMix mix) {
    glEnable(GL_BLEND);
    if (depth_mip) {
      glBlendEquationSeparate(GL_FUNC_ADD, GL_MAX);
      glBlendFunc(GL_ONE, GL_ONE);
    } else if (mix == core::ChannelMix::kComposite) {
      glBlendEquation(GL_FUNC_ADD);
      glBlendFuncSeparate(GL_ONE, GL_ONE, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    } else {
      glBlendEquation(GL_FUNC_ADD);
      glBlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    }
  };
  // label_mip: the MIP of the labelled channel, whose pixel keeps the colour of the label at the
  // largest t over all bricks: no blending, the depth test (depth decreasing in t, LESS) keeps the
  // largest, and on ties the brick drawn first (front-most), as the whole ray's strict maximum.
  // aux_pass: the overlay pass, blended "under" like DVR.
  // destination: the image `fb` draws into, read by DVR bricks for early ray termination (0: none).
  const auto brick_pass = [&](GLuint fb, int first, int count, bool mip_or_raw, bool label_mip = false,
                              bool aux_pass = false, GLuint destination = 0) -> core::Status {
    const gpu::ShaderProgram* pass = aux_program;
    if (!aux_pass) {
      auto p = pass_program(first, count);
      if (!p) return p.error();
      pass = p.value();
    }
    const gpu::ShaderProgram& bp = *pass;
    // The variant for bricks with empty cells inside (BrickOccupancy), when this pass has cells.
    const gpu::ShaderProgram* skipping = nullptr;
    if (occupancy_) {
      const int pass_first = aux_pass ? 0 : first;
      const int pass_count = aux_pass ? cast : count;
      if (!raw && occupancy_->begin_pass(f, block_volumes_, pass_first, pass_count)) {
        auto p = aux_pass ? program(false, true, false, false, false, true, false, 0, true) : pass_program(first, count, true);
        if (!p) return p.error();
        skipping = p.value();
        if (aux_pass && std::find(configured_.begin(), configured_.end(), skipping) == configured_.end()) {
          set_cast_uniforms(*skipping, f);
          configured_.push_back(skipping);
        }
        occupancy_->bind(*skipping, kOccupancyUnit);
      }
      occupancy_->set_pass_program(skipping);
    }
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fb);
    glUseProgram(bp.id());
    const bool refine = f.mip && !raw && !label_mip && !aux_pass && VolumeRenderer::mip_of_value_exact(f, first, count);
    const bool dvr = !mip_or_raw && !label_mip && !aux_pass;
    const bool read_destination = dvr && destination != 0;
    for (const gpu::ShaderProgram* program_of_pass : {&bp, skipping}) {
      if (program_of_pass == nullptr) continue;
      const gpu::ShaderProgram& pp = *program_of_pass;
      glProgramUniform1i(pp.id(), pp.uniform("u_channel_first"), first);
      glProgramUniform1i(pp.id(), pp.uniform("u_channel_count"), count);
      glProgramUniform1i(pp.id(), pp.uniform("u_mip_refine"), refine ? 1 : 0);
      if (dvr) {
        glProgramUniform1i(pp.id(), pp.uniform("u_read_destination"), read_destination ? 1 : 0);
        if (read_destination) glProgramUniform1i(pp.id(), pp.uniform("u_destination"), static_cast<GLint>(kDestinationUnit));
      }
    }
    glEnable(GL_BLEND);
    if (label_mip) {
      glDisable(GL_BLEND);
      static constexpr GLfloat kFar = 1.0f;
      glDepthMask(GL_TRUE);  // before the clear: the mask applies to it
      glClearNamedFramebufferfv(fb, GL_DEPTH, 0, &kFar);
      glEnable(GL_DEPTH_TEST);
      glDepthFunc(GL_LESS);
    } else if (mip_or_raw && !aux_pass) {
      glBlendEquation(GL_MAX);
    } else {
      glBlendEquation(GL_FUNC_ADD);
      glBlendFunc(GL_ONE_MINUS_DST_ALPHA, GL_ONE);  // front to back: the new brick goes under
    }
    if (read_destination) {
      glBindTextureUnit(kDestinationUnit, destination);
      glBindSampler(kDestinationUnit, 0);
    }
    glEnable(GL_SCISSOR_TEST);
    auto s = draw_bricks(bp, f, *timepoint, first, count, !raw, !aux_pass, read_destination);
    if (read_destination) glBindTextureUnit(kDestinationUnit, 0);  // never left bound beside its framebuffer
    if (occupancy_) occupancy_->set_pass_program(nullptr);
    glDisable(GL_SCISSOR_TEST);
    glDisable(GL_DEPTH_TEST);
    return s;
  };

  // Layer images are cached per (key, view, slot) like the whole path's (layer_cache.hpp). The
  // bricked overlays are host volumes the frame set-up does not identify: their identity joins
  // the signature, so a new mask or ID set is a new image.
  const std::shared_ptr<const core::Timepoint> no_timepoint;
  const std::shared_ptr<const core::Timepoint>& cache_timepoint = key == kUncachedKey ? no_timepoint : timepoint;
  const int slot_base = view * (LayerCache::kOverlaySlot + 1);
  std::uint64_t overlay_identity = f.overlay_revision;
  const auto mix_identity = [&](const void* p, std::uint64_t extra = 0) {
    overlay_identity = (overlay_identity ^ static_cast<std::uint64_t>(reinterpret_cast<std::uintptr_t>(p)) ^ extra) *
                       0x100000001b3ull;
  };
  for (const auto& m : slot_masks_) mix_identity(m.get());
  mix_identity(frame_labels_.get(), frame_labels_ ? labels.colors : 0u);
  // The image of block channels [first, first + count) in `slot`: the cached one, or cast now.
  // A labelled MIP channel needs the scratch target's depth buffer: cast there and copied.
  // count < 0: the overlay pass of every cast channel.
  const auto layer_image = [&](int slot, int first, int count, bool mip_pass, bool label_mip,
                               GLuint& image) -> core::Status {
    FrameSetup signature = layer_signature(f, first, count);
    signature.overlay_revision = overlay_identity;
    bool hit = false;
    auto entry = layers_.acquire(key, slot_base + slot, f.width, f.height, signature, cache_timepoint, frame_number_, hit);
    if (!entry) return entry.error();
    LayerCache::Entry& e = *entry.value();
    image = e.target.texture.id();
    if (hit) {
      ++counts_.layers_reused;
      return {};
    }
    const GLuint fb = label_mip ? t.scratch_fb.id() : e.target.framebuffer.id();
    glDisable(GL_SCISSOR_TEST);
    glClearNamedFramebufferfv(fb, GL_COLOR, 0, kClear);
    const bool aux_pass = count < 0;
    if (auto s = brick_pass(fb, aux_pass ? 0 : first, aux_pass ? cast : count, mip_pass, label_mip, aux_pass,
                            label_mip ? 0u : image);
        !s) {
      return s;
    }
    if (label_mip) {
      glCopyImageSubData(t.scratch_f32.id(), GL_TEXTURE_2D, 0, 0, 0, 0, image, GL_TEXTURE_2D, 0, 0, 0, 0, f.width,
                         f.height, 1);
    }
    ++counts_.layers_cast;
    LayerCache::fill(e, signature, cache_timepoint);
    return {};
  };

  core::Status status;
  GLuint view_image = t.view_f32.id();
  const bool one_plain_layer = f.layers.size() <= 1 && (f.layers.empty() || tone_is_identity(f.layers[0].tone));
  // One plain DVR layer's image is the view image; every other view image is drawn into cleared.
  const bool layer_is_view = cast > 0 && !raw && !f.mip && one_plain_layer;
  if (!layer_is_view) glClearNamedFramebufferfv(t.view_fb.id(), GL_COLOR, 0, kClear);
  if (cast == 0) {
    // Nothing visible: the view stays transparent.
  } else if (raw) {
    status = brick_pass(t.view_fb.id(), 0, 1, true);
  } else if (!f.mip && one_plain_layer) {
    // One layer of every channel without a tone: its image is the view image.
    status = layer_image(0, 0, cast, false, false, view_image);
  } else {
    // One accumulated image per layer (MIP: per channel), resolved like the unbricked layer
    // passes: tone mapped, then blended with the group's mix into the group image, which is tone
    // mapped and blended into the view with the view's mix. A group without its own tone that is
    // one layer, or the frame's only group, blends straight into the view.
    for (std::size_t g = 0; g < f.groups.size() && status; ++g) {
      const GroupSetup& group = f.groups[g];
      const bool direct = tone_is_identity(group.tone) && (group.layer_count == 1 || f.groups.size() == 1);
      if (!direct) {
        status = group_target_of(t);
        if (!status) break;
        glDisable(GL_SCISSOR_TEST);
        glClearNamedFramebufferfv(t.group_fb.id(), GL_COLOR, 0, kClear);
      }
      const GLuint destination = direct ? t.view_fb.id() : t.group_fb.id();
      const core::ChannelMix mix = direct && f.groups.size() > 1 ? f.channel_mix : group.mix;
      for (int l = group.first_layer; l < group.first_layer + group.layer_count && status; ++l) {
        const LayerSetup& layer = f.layers[static_cast<std::size_t>(l)];
        const glm::vec2 tone(layer.tone.x, layer.tone.y);
        GLuint image = 0;
        if (!f.mip) {
          status = layer_image(l, layer.first, layer.count, false, false, image);
          if (!status) break;
          mix_blend(false, mix);
          status = tone_image(image, layer.tone, destination);
          continue;
        }
        const int channels = f.colormap != 0 ? 1 : layer.count;
        // A tone that equalizes, or any tone over several channels, applies to the layer's whole
        // image: its channels are resolved into it untoned first (as the whole path's MIP layer).
        const bool whole_layer = layer.tone.z != 0.0f || (channels > 1 && !tone_is_identity(layer.tone));
        if (whole_layer) {
          if (!t.layer) {
            auto made = make_float_target(t.width, t.height);
            if (!made) {
              status = made.error();
              break;
            }
            t.layer = std::make_unique<FloatTarget>(std::move(made.value()));
          }
          glDisable(GL_SCISSOR_TEST);
          glClearNamedFramebufferfv(t.layer->framebuffer.id(), GL_COLOR, 0, kClear);
        }
        for (int c = layer.first; c < layer.first + channels && status; ++c) {
          const bool label_mip = labelled && c == f.label_block;
          status = layer_image(c, c, 1, true, label_mip, image);
          if (!status) break;
          if (whole_layer) {
            mix_blend(true, mix);  // the channels of one MIP layer: colour added, alpha max
            resolve_image(image, true, c, glm::vec2(1.0f), label_mip, t.layer->framebuffer.id(), true);
            continue;
          }
          // Channels of one layer add (alpha max) as in the single-pass MIP; layers use the group mix.
          mix_blend(layer.count > 1 || mix == core::ChannelMix::kDepth, mix);
          resolve_image(image, true, c, tone, label_mip, destination);
        }
        if (!status || !whole_layer) continue;
        mix_blend(false, mix);
        status = tone_image(t.layer->texture.id(), layer.tone, destination, f.colormap);
      }
      if (!status || direct) continue;
      mix_blend(false, f.channel_mix);
      status = tone_image(t.group_f32.id(), group.tone, t.view_fb.id());
    }
  }
  // The overlay pass image, cached like a layer's, and the shadow's blur of it.
  GLuint aux_image = 0;
  if (status && aux) {
    glDisable(GL_BLEND);
    status = layer_image(LayerCache::kOverlaySlot, 0, -1, false, false, aux_image);
    if (status && f.shadow_overlay > 0.0f) {
      glDisable(GL_SCISSOR_TEST);
      status = passes_.build_pyramid(aux_image, f.width, f.height, t.aux_pyramid.data(), ImagePasses::kShadowLevel);
      glViewport(0, 0, f.width, f.height);
    }
  }
  glDisable(GL_BLEND);
  glBlendEquation(GL_FUNC_ADD);
  glDisable(GL_SCISSOR_TEST);

  if (status) {
    // The whole path's finish pass: view tone (with equalization), overlays, background.
    const glm::vec3 view_tone = raw ? glm::vec3(1.0f, 1.0f, 0.0f) : f.view_tone;
    const bool overlays = ImagePasses::draws_overlays(aux_image, f.shading_overlay, f.shadow_overlay);
    auto finish = passes_.program(ImagePasses::Pass::kFinish, view_tone, overlays);
    if (!finish) {
      status = finish.error();
    } else {
      const gpu::ShaderProgram& fp = *finish.value();
      glBindFramebuffer(GL_DRAW_FRAMEBUFFER, t.output_fb.id());
      glUseProgram(fp.id());
      glProgramUniform3fv(fp.id(), fp.uniform("u_background"), 1, glm::value_ptr(f.background));
      if (overlays) {
        passes_.bind_overlays(fp, aux_image, t.aux_pyramid[ImagePasses::kShadowLevel - 1].texture.id(),
                              f.shading_overlay, f.shadow_overlay, f.shadow_direction, f.width, f.height);
      }
      status = passes_.draw(view_image, f.width, f.height, view_tone, fp, t.pyramid);
    }
  }
  for (GLuint i = 0; i <= kLabelColorUnit; ++i) {
    glBindTextureUnit(i, 0);
    glBindSampler(i, 0);
  }
  glBindTextureUnit(kOccupancyUnit, 0);
  if (occupancy_) frame_stats_.samples_skipped += occupancy_->take_skipped_samples();
  for (auto& v : block_volumes_) v.reset();  // never keep host data alive between frames
  for (auto& m : slot_masks_) m.reset();
  frame_labels_.reset();
  frame_label_occupied_ = nullptr;
  glUseProgram(0);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glBindVertexArray(0);
  layers_.trim(frame_number_);
  output_framebuffer_ = t.output_fb.id();
  last_targets_ = &t;
  last_view_image_ = view_image;
  if (!status) return status;
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) return gl_failure("drawing bricks failed", err);
  return {};
}

void BrickRenderer::prefetch(const FrameSetup& f, const std::shared_ptr<const core::Timepoint>& drawn,
                             const std::shared_ptr<const core::Timepoint>& next, bool around) {
  if (!cache_.loading() || order_.empty() || !drawn) return;
  const bool raw = f.raw_channel >= 0;
  const int cast = raw ? 1 : static_cast<int>(f.cast_channels.size());
  std::array<std::shared_ptr<const core::Volume>, kMaxChannels> volumes{};
  std::array<VolumeBricks*, kMaxChannels> bricks{};
  // The streamed channels of `tp` drawn by this frame, with the layout order_ was sorted for.
  const auto gather = [&](const core::Timepoint& tp) {
    bool any = false;
    for (int i = 0; i < cast; ++i) {
      const auto channel = static_cast<std::size_t>(raw ? f.raw_channel : f.cast_channels[static_cast<std::size_t>(i)]);
      volumes[static_cast<std::size_t>(i)].reset();
      bricks[static_cast<std::size_t>(i)] = nullptr;
      if (channel >= tp.channels.size() || !tp.channels[channel] || !tp.channels[channel]->is_streamed()) continue;
      VolumeBricks& vb = bricks_of(tp.channels[channel]);
      if (vb.layout.bricks.size() != order_.size()) continue;
      volumes[static_cast<std::size_t>(i)] = tp.channels[channel];
      bricks[static_cast<std::size_t>(i)] = &vb;
      any = true;
    }
    return any;
  };
  // Plans brick `index` of every gathered channel it is not empty for (unknown ranges are read).
  const auto plan = [&](int index) {
    for (int i = 0; i < cast; ++i) {
      const VolumeBricks* vb = bricks[static_cast<std::size_t>(i)];
      if (vb == nullptr) continue;
      const float* range = &vb->ranges[static_cast<std::size_t>(index) * 2];
      if (!raw && transparent_range(f.channel_block[static_cast<std::size_t>(i)], range[0], range[1])) continue;
      cache_.plan_add(volumes[static_cast<std::size_t>(i)], vb->layout, index);
    }
  };
  glm::ivec4 rect;
  if (next && next != drawn && gather(*next)) {
    // Playing: the next timepoint's bricks this view shows, nearest first.
    cache_.plan_begin(BrickCache::PlanKind::kNextTimepoint);
    const BrickLayout* layout = nullptr;
    for (const VolumeBricks* vb : bricks) {
      if (vb != nullptr && layout == nullptr) layout = &vb->layout;
    }
    for (int index : order_) {
      if (screen_rect(f, layout->bricks[static_cast<std::size_t>(index)], rect)) plan(index);
    }
    cache_.plan_end();
  } else if (around && gather(*drawn)) {
    // Bricks off screen next to one on screen (a pan or zoom-out shows them first).
    const BrickLayout* layout = nullptr;
    for (const VolumeBricks* vb : bricks) {
      if (vb != nullptr) layout = &vb->layout;
    }
    on_screen_.assign(layout->bricks.size(), 0);
    for (std::size_t b = 0; b < layout->bricks.size(); ++b) on_screen_[b] = screen_rect(f, layout->bricks[b], rect) ? 1 : 0;
    const glm::ivec3 grid = layout->grid;
    cache_.plan_begin(BrickCache::PlanKind::kAround);
    for (int index : order_) {
      if (on_screen_[static_cast<std::size_t>(index)] != 0) continue;
      const glm::ivec3 at = layout->bricks[static_cast<std::size_t>(index)].index;
      bool beside = false;
      for (int axis = 0; axis < 3 && !beside; ++axis) {
        for (int step : {-1, 1}) {
          glm::ivec3 n = at;
          n[axis] += step;
          if (n[axis] < 0 || n[axis] >= grid[axis]) continue;
          beside = beside || on_screen_[static_cast<std::size_t>((n.z * grid.y + n.y) * grid.x + n.x)] != 0;
        }
      }
      if (beside) plan(index);
    }
    cache_.plan_end();
  }
}

core::Status BrickRenderer::read_last_view_image(glm::vec3 view_tone, std::vector<float>& out) {
  out.clear();
  if (last_targets_ == nullptr) return core::make_error(core::ErrorCode::kInternal, "nothing drawn yet");
  Targets& t = *last_targets_;
  // The finish pass writes RGBA8 over the background; the same 2D pass into the float scratch
  // target keeps the toned colour unclamped. The scratch image is free after a draw.
  glViewport(0, 0, t.width, t.height);
  glDisable(GL_BLEND);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_SCISSOR_TEST);
  glBindVertexArray(empty_vao_.id());
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, t.scratch_fb.id());
  auto program = passes_.program(ImagePasses::Pass::kCompose, view_tone);
  if (!program) return program.error();
  core::Status status = passes_.draw(last_view_image_, t.width, t.height, view_tone, *program.value(), t.pyramid);
  for (GLuint unit = 0; unit <= static_cast<GLuint>(ImagePasses::kEqualizeLevels); ++unit) {
    glBindTextureUnit(unit, 0);
    glBindSampler(unit, 0);
  }
  glUseProgram(0);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glBindVertexArray(0);
  if (!status) return status;
  out.resize(static_cast<std::size_t>(t.width) * static_cast<std::size_t>(t.height) * 4u);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glGetTextureImage(t.scratch_f32.id(), 0, GL_RGBA, GL_FLOAT, static_cast<GLsizei>(out.size() * sizeof(float)), out.data());
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) {
    out.clear();
    return gl_failure("reading the bricked view image failed", err);
  }
  return {};
}

void BrickRenderer::read_last_float_red(std::vector<float>& out) {
  out.clear();
  if (last_targets_ == nullptr) return;
  out.resize(static_cast<std::size_t>(last_targets_->width) * static_cast<std::size_t>(last_targets_->height));
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glGetTextureImage(last_view_image_, 0, GL_RED, GL_FLOAT, static_cast<GLsizei>(out.size() * sizeof(float)),
                    out.data());
}

OccupancyCounts BrickRenderer::occupancy_counts() const {
  return occupancy_ ? occupancy_->counts() : OccupancyCounts{};  // none without skipping
}

}  // namespace fluocast::render
