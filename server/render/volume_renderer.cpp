#include "render/volume_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <glm/gtc/type_ptr.hpp>

#include "render/occupancy_texture.hpp"

namespace fluocast::render {

namespace {

constexpr std::size_t kMaxTargets = 4;
constexpr GLint kFirstMaskUnit = kMaxChannels + 1;  // after the channels and the occupancy grid
constexpr GLint kLabelUnit = kFirstMaskUnit + kMaxMasks;  // then the label IDs and their colours
constexpr GLint kLabelColorUnit = kLabelUnit + 1;

// The label textures of the frame's label channel, or nullptr when the caller has none (then the
// frame is drawn without labels rather than with an unbound sampler).
const OverlayTextures* label_textures(const FrameSetup& f, const std::vector<OverlayTextures>& overlays) {
  if (f.label_block < 0 || static_cast<std::size_t>(f.label_block) >= f.cast_channels.size()) return nullptr;
  const auto channel = static_cast<std::size_t>(f.cast_channels[static_cast<std::size_t>(f.label_block)]);
  if (channel >= overlays.size() || overlays[channel].labels == 0 || overlays[channel].label_colors == 0) return nullptr;
  return &overlays[channel];
}

core::Error gpu_error(const std::string& what, GLenum err) {
  return core::make_error(core::ErrorCode::kGpu, what + " (GL error 0x" + [&] {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%04x", static_cast<unsigned>(err));
    return std::string(buf);
  }() + ")");
}

std::string max_channels_define() { return "MAX_CHANNELS " + std::to_string(kMaxChannels); }

}  // namespace

core::Result<std::unique_ptr<VolumeRenderer>> VolumeRenderer::create(gpu::ShaderLibrary& shaders, Options options) {
  std::unique_ptr<VolumeRenderer> r(new VolumeRenderer(shaders, options));
  if (options.count_skipped_samples) {
    r->skip_counter_ = gpu::Buffer::create();
    glNamedBufferStorage(r->skip_counter_.id(), sizeof(GLuint), nullptr, GL_DYNAMIC_STORAGE_BIT);
  }
  r->skip_rule_ = skip_rule_for(reinterpret_cast<const char*>(glGetString(GL_RENDERER)), options.count_skipped_samples);
  r->empty_vao_ = gpu::VertexArray::create();
  r->channel_ubo_ = gpu::Buffer::create();
  glNamedBufferStorage(r->channel_ubo_.id(), sizeof(GpuChannelTf) * kMaxChannels, nullptr, GL_DYNAMIC_STORAGE_BIT);
  // Volume textures are filtered by this sampler, so texture state never decides the optics.
  r->volume_sampler_ = gpu::Sampler::create();
  glSamplerParameteri(r->volume_sampler_.id(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glSamplerParameteri(r->volume_sampler_.id(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glSamplerParameteri(r->volume_sampler_.id(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glSamplerParameteri(r->volume_sampler_.id(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glSamplerParameteri(r->volume_sampler_.id(), GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
  for (bool mip : {false, true}) {
    if (auto p = r->raycast_program(mip, false); !p) return p.error();
  }
  auto passes = ImagePasses::create(shaders);
  if (!passes) return passes.error();
  r->passes_ = std::move(passes.value());
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) return gpu_error("renderer set-up failed", err);
  return r;
}

core::Result<const gpu::ShaderProgram*> VolumeRenderer::raycast_program(bool mip, bool gradients, bool raw,
                                                                        bool overlays, bool labels, bool aux,
                                                                        bool mip_of_value, bool one_channel,
                                                                        unsigned tf_bits, bool skip) {
  overlays = overlays && !raw && !aux;
  skip = skip && !raw;
  labels = labels && overlays;
  gradients = gradients || labels;  // MIP + shading shades by the gradient at the maximum
  if (aux) {
    mip = false;
    gradients = true;
  }
  const std::size_t variant = (mip ? 1u : 0u) | (gradients ? 2u : 0u) | (raw ? 4u : 0u) | (overlays ? 8u : 0u) |
                              (labels ? 16u : 0u) | (aux ? 32u : 0u);
  mip_of_value = mip_of_value && mip && !raw && !overlays && !aux;
  one_channel = one_channel && !raw;
  if (raw) tf_bits = 0;  // the raw projection has no transfer function
  tf_bits &= (1u << kTfSpecializationBits) - 1u;
  const std::size_t variant_index =
      variant | (mip_of_value ? 64u : 0u) | (one_channel ? 128u : 0u) | (skip ? 256u : 0u) |
      (static_cast<std::size_t>(tf_bits) << 9);
  if (raycast_programs_[variant_index] != nullptr) return raycast_programs_[variant_index];
  auto program = compile_raycast(mip, gradients, raw, overlays, labels, aux, mip_of_value, one_channel, tf_bits, skip);
  if (program) raycast_programs_[variant_index] = program.value();
  return program;
}

core::Result<const gpu::ShaderProgram*> VolumeRenderer::compile_raycast(bool mip, bool gradients, bool raw,
                                                                        bool overlays, bool labels, bool aux,
                                                                        bool mip_of_value, bool one_channel,
                                                                        unsigned tf_bits, bool skip) {
  gpu::ProgramDesc desc;
  desc.stages = {{GL_VERTEX_SHADER, "fullscreen.vert.glsl"}, {GL_FRAGMENT_SHADER, "raycast.frag.glsl"}};
  desc.defines.push_back(max_channels_define());
  if (raw) {
    desc.defines.push_back("MODE_RAW_MIP");
    return shaders_.program(desc);
  }
  if (mip) desc.defines.push_back("MODE_MIP");
  if (mip_of_value) desc.defines.push_back("MIP_OF_VALUE");
  if (one_channel) desc.defines.push_back("ONE_CHANNEL");
  if (aux) desc.defines.push_back("MODE_AUX");
  if (gradients) desc.defines.push_back("GRADIENTS");
  if (tf_bits & kTfPlainWindow) desc.defines.push_back("TF_PLAIN_WINDOW");
  if (tf_bits & kTfNoBoundary) desc.defines.push_back("TF_NO_BOUNDARY");
  if (tf_bits & kTfGammaOne) desc.defines.push_back("TF_GAMMA_ONE");
  if (tf_bits & kTfAlphaPowerOne) desc.defines.push_back("TF_ALPHA_POWER_ONE");
  if (tf_bits & kTfNoShading) desc.defines.push_back("TF_NO_SHADING");
  if (overlays) {
    desc.defines.push_back("OVERLAYS");
    desc.defines.push_back("MAX_MASKS " + std::to_string(kMaxMasks));
    if (labels) desc.defines.push_back("LABELS");
  }
  if (skip) {
    desc.defines.push_back("SKIP_EMPTY");
    if (options_.count_skipped_samples) desc.defines.push_back("COUNT_SKIPS");
  }
  return shaders_.program(desc);
}

core::Result<VolumeRenderer::Targets*> VolumeRenderer::targets_for(int width, int height) {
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
  t.color_f32 = gpu::Texture::create(GL_TEXTURE_2D);
  glTextureStorage2D(t.color_f32.id(), 1, GL_RGBA32F, width, height);
  glTextureParameteri(t.color_f32.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(t.color_f32.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  t.volume_fb = gpu::Framebuffer::create();
  glNamedFramebufferTexture(t.volume_fb.id(), GL_COLOR_ATTACHMENT0, t.color_f32.id(), 0);
  t.color_u8 = gpu::Texture::create(GL_TEXTURE_2D);
  glTextureStorage2D(t.color_u8.id(), 1, GL_RGBA8, width, height);
  t.output_fb = gpu::Framebuffer::create();
  glNamedFramebufferTexture(t.output_fb.id(), GL_COLOR_ATTACHMENT0, t.color_u8.id(), 0);
  for (GLuint fb : {t.volume_fb.id(), t.output_fb.id()}) {
    if (glCheckNamedFramebufferStatus(fb, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      gpu::take_gl_error();
      return core::make_error(core::ErrorCode::kGpu, "render target " + std::to_string(width) + "x" +
                                                         std::to_string(height) + " is incomplete");
    }
  }
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) return gpu_error("allocating render targets failed", err);
  targets_.push_front(std::move(t));
  return &targets_.front();
}

void VolumeRenderer::set_cast_uniforms(const gpu::ShaderProgram& rp, const FrameSetup& f) {
  // Sampler i reads unit i; slots past u_channel_count are never sampled.
  static constexpr GLint kUnits[kMaxChannels] = {0, 1, 2, 3, 4, 5, 6, 7};
  glProgramUniform1iv(rp.id(), rp.uniform("u_volumes"), kMaxChannels, kUnits);
  glProgramUniform2f(rp.id(), rp.uniform("u_viewport"), static_cast<float>(f.width), static_cast<float>(f.height));
  glProgramUniform1i(rp.id(), rp.uniform("u_perspective"), f.perspective ? 1 : 0);
  glProgramUniform3fv(rp.id(), rp.uniform("u_eye"), 1, glm::value_ptr(f.eye));
  glProgramUniform3fv(rp.id(), rp.uniform("u_right"), 1, glm::value_ptr(f.right));
  glProgramUniform3fv(rp.id(), rp.uniform("u_up"), 1, glm::value_ptr(f.up));
  glProgramUniform3fv(rp.id(), rp.uniform("u_forward"), 1, glm::value_ptr(f.forward));
  glProgramUniform2fv(rp.id(), rp.uniform("u_half_view"), 1, glm::value_ptr(f.half_view));
  glProgramUniform3fv(rp.id(), rp.uniform("u_box_lo"), 1, glm::value_ptr(f.box_lo));
  glProgramUniform3fv(rp.id(), rp.uniform("u_box_hi"), 1, glm::value_ptr(f.box_hi));
  glProgramUniform3fv(rp.id(), rp.uniform("u_extent"), 1, glm::value_ptr(f.extent));
  glProgramUniformMatrix3fv(rp.id(), rp.uniform("u_clip_from_world"), 1, GL_FALSE, glm::value_ptr(f.clip_from_world));
  glProgramUniform3fv(rp.id(), rp.uniform("u_clip_lo"), 1, glm::value_ptr(f.clip_lo));
  glProgramUniform3fv(rp.id(), rp.uniform("u_clip_hi"), 1, glm::value_ptr(f.clip_hi));
  glProgramUniform1f(rp.id(), rp.uniform("u_step"), f.step_um);
  glProgramUniform1f(rp.id(), rp.uniform("u_step_ratio"), f.step_ratio);
  glProgramUniform1i(rp.id(), rp.uniform("u_max_steps"), f.max_steps);
  const glm::vec3 texel = 1.0f / glm::vec3(f.dims);
  glProgramUniform3fv(rp.id(), rp.uniform("u_texel"), 1, glm::value_ptr(texel));
  glProgramUniform3fv(rp.id(), rp.uniform("u_spacing"), 1, glm::value_ptr(f.spacing));
  glProgramUniform3fv(rp.id(), rp.uniform("u_background"), 1, glm::value_ptr(f.background));
  glProgramUniform1f(rp.id(), rp.uniform("u_depth_cue"), f.depth_cue);
  glProgramUniform2fv(rp.id(), rp.uniform("u_depth_range"), 1, glm::value_ptr(f.depth_range));
  glProgramUniform1i(rp.id(), rp.uniform("u_colormap"), f.colormap);
}

// SPEC §2 t is non-decreasing in the sample value x when the channel is not inverted, nothing is
// cut above (high threshold >= 1 >= x) and boundary extraction is off; then the maximum of t along
// a ray is t of the maximum x, bit for bit, and MIP can take the maximum of x and evaluate the
// transfer function once per ray (MIP_OF_VALUE) instead of once per sample.
bool VolumeRenderer::mip_of_value_exact(const FrameSetup& f, int first, int count) {
  if (!f.mip || f.overlays || count <= 0) return false;
  for (int i = first; i < first + count; ++i) {
    const GpuChannelTf& tf = f.channel_block[static_cast<std::size_t>(i)];
    if (tf.window[3] > 0.5f || tf.window[1] < 1.0f || tf.boundary[3] > 0.5f) return false;
  }
  return true;
}

core::Status VolumeRenderer::cast(const FrameSetup& f, const std::vector<ChannelTexture>& textures,
                                  const std::vector<OverlayTextures>& overlays, GLuint framebuffer, int first, int count,
                                  bool aux) {
  const bool raw = f.raw_channel >= 0;
  const bool with_overlays = f.overlays && !raw && !aux;
  const bool labels = with_overlays && label_textures(f, overlays) != nullptr;
  const unsigned tf_bits = options_.specialize_transfer_function && !raw
                              ? tf_specializations(f.channel_block.data() + first, count)
                              : 0u;
  // Skipping where it pays (Options::skip_empty_space, occupancy_grid.hpp).
  OccupancyCache::Entry* occupancy = options_.skip_empty_space && !raw ? fill_occupancy(f, textures, first, count) : nullptr;
  const bool skip = occupancy != nullptr && occupancy->skip;
  auto program = raycast_program(f.mip, f.gradients, raw, with_overlays, labels, aux,
                                 mip_of_value_exact(f, first, count), count == 1, tf_bits, skip);
  if (!program) return program.error();
  if (tf_bits != 0) ++counts_.specialized_casts;
  const gpu::ShaderProgram& rp = *program.value();
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, framebuffer);
  glDisable(GL_BLEND);
  glUseProgram(rp.id());
  set_cast_uniforms(rp, f);
  if (with_overlays) bind_overlays(rp, f, overlays);
  if (labels) bind_labels(rp, f, overlays);
  if (skip) {
    glProgramUniform1i(rp.id(), rp.uniform("u_occupancy"), kMaxChannels);
    const glm::vec3 dims(f.dims);
    glProgramUniform3fv(rp.id(), rp.uniform("u_dims"), 1, glm::value_ptr(dims));
    glProgramUniform3iv(rp.id(), rp.uniform("u_brick_dims"), 1, glm::value_ptr(occupancy->grid.dims));
    glProgramUniform1i(rp.id(), rp.uniform("u_brick_size"), occupancy->grid.cell_size);
    if (skip_counter_) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, skip_counter_.id());
    OccupancyCache::bind(*occupancy, static_cast<GLuint>(kMaxChannels));
  }
  glProgramUniform1i(rp.id(), rp.uniform("u_channel_first"), first);
  glProgramUniform1i(rp.id(), rp.uniform("u_channel_count"), count);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  ++counts_.layers_cast;
  return {};
}

core::Status VolumeRenderer::compose(Targets& t, GLuint source, glm::vec3 tone, const gpu::ShaderProgram& program,
                                     int colormap) {
  return passes_.draw(source, t.width, t.height, tone, program, t.pyramid, colormap);
}

core::Status VolumeRenderer::compose(Targets& t, GLuint source, glm::vec3 tone, int colormap) {
  auto program = passes_.program(ImagePasses::Pass::kCompose, tone);
  if (!program) return program.error();
  return compose(t, source, tone, *program.value(), colormap);
}

void VolumeRenderer::set_blend(core::ChannelMix mix) {
  // Colour is premultiplied: added (composite) or "over" with later images on top (layered);
  // alpha always combines as "over".
  glEnable(GL_BLEND);
  glBlendEquation(GL_FUNC_ADD);
  if (mix == core::ChannelMix::kComposite) {
    glBlendFuncSeparate(GL_ONE, GL_ONE, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  } else {
    glBlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  }
}

core::Status VolumeRenderer::draw(std::uint64_t key, const std::shared_ptr<const core::Timepoint>& timepoint,
                                  const FrameSetup& f, const std::vector<ChannelTexture>& textures,
                                  const std::vector<OverlayTextures>& overlays, int view) {
  counts_ = {};
  // The views of one tiled frame share a frame number: trimming never drops an earlier view's layers.
  if (view == 0) ++frame_number_;
  last_targets_ = nullptr;  // set again when this draw succeeds
  last_key_ = key;
  const int slot_base = view * (LayerCache::kOverlaySlot + 1);
  auto targets = targets_for(f.width, f.height);
  if (!targets) return targets.error();
  Targets& t = **targets;
  const bool raw = f.raw_channel >= 0;

  glViewport(0, 0, f.width, f.height);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_BLEND);
  glBindVertexArray(empty_vao_.id());
  const int cast_count = raw ? 1 : static_cast<int>(f.cast_channels.size());
  if (cast_count > 0) {
    glNamedBufferSubData(channel_ubo_.id(), 0, static_cast<GLsizeiptr>(sizeof(GpuChannelTf) * cast_count),
                         f.channel_block.data());
  }
  glBindBufferBase(GL_UNIFORM_BUFFER, 0, channel_ubo_.id());
  for (int i = 0; i < cast_count; ++i) {
    const ChannelTexture& channel =
        textures[static_cast<std::size_t>(raw ? f.raw_channel : f.cast_channels[static_cast<std::size_t>(i)])];
    glBindTextureUnit(static_cast<GLuint>(i), channel.volume.id());
    glBindSampler(static_cast<GLuint>(i), volume_sampler_.id());
  }
  if (skip_counter_) {
    const GLuint zero = 0;
    glNamedBufferSubData(skip_counter_.id(), 0, sizeof zero, &zero);
  }

  static constexpr GLfloat kClear[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  core::Status status;
  GLuint view_image = t.color_f32.id();  // or the layer image when it is the view image
  if (raw) {
    status = cast(f, textures, overlays, t.volume_fb.id(), 0, 1, false);
  } else {
    // 1. Layer images: cast, or reused from the cache when nothing they depend on changed.
    std::array<GLuint, kMaxChannels> layer_images{};
    for (std::size_t l = 0; l < f.layers.size() && status; ++l) {
      const LayerSetup& layer = f.layers[l];
      const FrameSetup signature = layer_signature(f, layer.first, layer.count);
      bool hit = false;
      auto entry = layers_.acquire(key, slot_base + static_cast<int>(l), f.width, f.height, signature, timepoint,
                                   frame_number_, hit);
      if (!entry) return entry.error();
      layer_images[l] = entry.value()->target.texture.id();
      if (hit) {
        ++counts_.layers_reused;
        continue;
      }
      status = cast(f, textures, overlays, entry.value()->target.framebuffer.id(), layer.first, layer.count, false);
      if (status) LayerCache::fill(*entry.value(), signature, timepoint);
    }
    // 2. The overlay pass (SPEC §4), cached the same way.
    GLuint aux_image = 0;
    if (status && f.needs_aux() && cast_count > 0) {
      const FrameSetup signature = layer_signature(f, 0, -1);
      bool hit = false;
      auto entry = layers_.acquire(key, slot_base + LayerCache::kOverlaySlot, f.width, f.height, signature, timepoint,
                                   frame_number_, hit);
      if (!entry) return entry.error();
      aux_image = entry.value()->target.texture.id();
      if (hit) {
        ++counts_.layers_reused;
      } else {
        status = cast(f, textures, overlays, entry.value()->target.framebuffer.id(), 0, cast_count, true);
        if (status) LayerCache::fill(*entry.value(), signature, timepoint);
      }
      if (status && f.shadow_overlay > 0.0f) {
        status = passes_.build_pyramid(aux_image, f.width, f.height, t.aux_pyramid.data(), kShadowLevel);
      }
    }
    // 3. 2D passes: layers -> group images -> the view image. One layer with neither a layer
    // nor a group tone nor a colormap is the view image itself (its compose pass would only copy
    // it, up to the rounding of the identity tone): the finish pass reads the layer image.
    glViewport(0, 0, f.width, f.height);
    const bool layer_is_view = f.groups.size() == 1 && f.groups[0].layer_count == 1 && f.colormap == 0 &&
                               tone_is_identity(f.groups[0].tone) &&
                               tone_is_identity(f.layers[static_cast<std::size_t>(f.groups[0].first_layer)].tone);
    if (layer_is_view) {
      view_image = layer_images[static_cast<std::size_t>(f.groups[0].first_layer)];
    } else {
      glClearNamedFramebufferfv(t.volume_fb.id(), GL_COLOR, 0, kClear);
    }
    for (std::size_t g = 0; g < f.groups.size() && status && !layer_is_view; ++g) {
      const GroupSetup& group = f.groups[g];
      if (group.layer_count == 1 && tone_is_identity(group.tone)) {
        // A group of one layer without its own tone: straight into the view image.
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, t.volume_fb.id());
        set_blend(f.channel_mix);
        status = compose(t, layer_images[static_cast<std::size_t>(group.first_layer)],
                         f.layers[static_cast<std::size_t>(group.first_layer)].tone, f.colormap);
        continue;
      }
      if (!t.group) {
        auto made = make_float_target(f.width, f.height);
        if (!made) return made.error();
        t.group = std::make_unique<FloatTarget>(std::move(made.value()));
      }
      glClearNamedFramebufferfv(t.group->framebuffer.id(), GL_COLOR, 0, kClear);
      for (int l = group.first_layer; l < group.first_layer + group.layer_count && status; ++l) {
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, t.group->framebuffer.id());
        set_blend(group.mix);
        status = compose(t, layer_images[static_cast<std::size_t>(l)], f.layers[static_cast<std::size_t>(l)].tone,
                         f.colormap);
      }
      if (!status) break;
      glBindFramebuffer(GL_DRAW_FRAMEBUFFER, t.volume_fb.id());
      set_blend(f.channel_mix);
      status = compose(t, t.group->texture.id(), group.tone);
    }
    glDisable(GL_BLEND);
    // 4. Finish: view tone, overlays, background.
    const bool overlays = ImagePasses::draws_overlays(aux_image, f.shading_overlay, f.shadow_overlay);
    auto finish = passes_.program(ImagePasses::Pass::kFinish, f.view_tone, overlays);
    if (status && !finish) status = finish.error();
    if (status) {
      const gpu::ShaderProgram& fp = *finish.value();
      glBindFramebuffer(GL_DRAW_FRAMEBUFFER, t.output_fb.id());
      glUseProgram(fp.id());
      glProgramUniform3fv(fp.id(), fp.uniform("u_background"), 1, glm::value_ptr(f.background));
      if (overlays) {
        passes_.bind_overlays(fp, aux_image, t.aux_pyramid[kShadowLevel - 1].texture.id(), f.shading_overlay,
                              f.shadow_overlay, f.shadow_direction, f.width, f.height);
      }
      status = compose(t, view_image, f.view_tone, fp);
    }
  }
  if (status && raw) {
    const glm::vec3 identity(1.0f, 1.0f, 0.0f);
    auto finish = passes_.program(ImagePasses::Pass::kFinish, identity);
    if (!finish) return finish.error();
    const gpu::ShaderProgram& fp = *finish.value();
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, t.output_fb.id());
    glUseProgram(fp.id());
    glProgramUniform3fv(fp.id(), fp.uniform("u_background"), 1, glm::value_ptr(f.background));
    status = compose(t, t.color_f32.id(), identity, fp);
  }

  // Leave no state that could outlive an object destroyed later.
  for (GLuint unit = 0; unit <= static_cast<GLuint>(kMaxChannels); ++unit) {
    glBindTextureUnit(unit, 0);
    glBindSampler(unit, 0);
  }
  if (f.overlays) {
    for (int slot = 0; slot < kMaxMasks; ++slot) {
      glBindTextureUnit(static_cast<GLuint>(kFirstMaskUnit + slot), 0);
      glBindSampler(static_cast<GLuint>(kFirstMaskUnit + slot), 0);
    }
    glBindTextureUnit(static_cast<GLuint>(kLabelUnit), 0);
    glBindTextureUnit(static_cast<GLuint>(kLabelColorUnit), 0);
  }
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, 0);
  glDisable(GL_BLEND);
  glUseProgram(0);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glBindVertexArray(0);
  layers_.trim(frame_number_);
  if (!status) return status;
  output_framebuffer_ = t.output_fb.id();
  last_targets_ = &t;
  last_view_image_ = view_image;
  last_view_tone_ = raw ? glm::vec3(1.0f, 1.0f, 0.0f) : f.view_tone;
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) return gpu_error("drawing the frame failed", err);
  return {};
}

void VolumeRenderer::forget(std::uint64_t key) {
  layers_.forget(key);
  // The last view image may have been one of the key's layer images.
  if (key == last_key_ && last_targets_ != nullptr && last_view_image_ != last_targets_->color_f32.id()) {
    last_targets_ = nullptr;
  }
}

void VolumeRenderer::bind_overlays(const gpu::ShaderProgram& rp, const FrameSetup& f,
                                   const std::vector<OverlayTextures>& overlays) {
  // Units: channels 0..kMaxChannels-1, the occupancy grid kMaxChannels, then the mask slots.
  static constexpr GLint kMaskUnits[kMaxMasks] = {kFirstMaskUnit, kFirstMaskUnit + 1, kFirstMaskUnit + 2,
                                                  kFirstMaskUnit + 3};
  GLint slots[kMaxChannels];
  GLfloat tints[kMaxChannels * 3] = {};
  for (int i = 0; i < kMaxChannels; ++i) slots[i] = -1;
  for (std::size_t i = 0; i < f.mask_slot.size(); ++i) {
    const int slot = f.mask_slot[i];
    const int channel = slot >= 0 ? f.mask_channels[static_cast<std::size_t>(slot)] : -1;
    // A mask that is gone by now (the caller dropped it) is drawn untinted rather than unbound.
    const GLuint texture = channel >= 0 && static_cast<std::size_t>(channel) < overlays.size()
                               ? overlays[static_cast<std::size_t>(channel)].selection_mask
                               : 0;
    if (texture != 0) {
      slots[i] = slot;
      glBindTextureUnit(static_cast<GLuint>(kFirstMaskUnit + slot), texture);
      glBindSampler(static_cast<GLuint>(kFirstMaskUnit + slot), volume_sampler_.id());
    }
    for (int k = 0; k < 3; ++k) tints[i * 3 + k] = f.mask_tint[i][k];
  }
  glProgramUniform1iv(rp.id(), rp.uniform("u_masks"), kMaxMasks, kMaskUnits);
  glProgramUniform1iv(rp.id(), rp.uniform("u_mask_slot"), kMaxChannels, slots);
  glProgramUniform3fv(rp.id(), rp.uniform("u_mask_tint"), kMaxChannels, tints);
}

bool VolumeRenderer::bind_labels(const gpu::ShaderProgram& rp, const FrameSetup& f,
                                 const std::vector<OverlayTextures>& overlays) {
  const OverlayTextures* t = label_textures(f, overlays);
  if (t == nullptr) return false;
  // Integer IDs are fetched with texelFetch (no sampler filtering); the colours are a buffer texture.
  glBindTextureUnit(static_cast<GLuint>(kLabelUnit), t->labels);
  glBindSampler(static_cast<GLuint>(kLabelUnit), 0);
  glBindTextureUnit(static_cast<GLuint>(kLabelColorUnit), t->label_colors);
  glBindSampler(static_cast<GLuint>(kLabelColorUnit), 0);
  glProgramUniform1i(rp.id(), rp.uniform("u_labels"), kLabelUnit);
  glProgramUniform1i(rp.id(), rp.uniform("u_label_colors"), kLabelColorUnit);
  glProgramUniform1i(rp.id(), rp.uniform("u_label_channel"), f.label_block);
  glProgramUniform1ui(rp.id(), rp.uniform("u_label_highlight"), f.label_highlight);
  glProgramUniform1i(rp.id(), rp.uniform("u_label_mip_shaded"), f.label_mip_shaded ? 1 : 0);
  glProgramUniform1f(rp.id(), rp.uniform("u_label_dimming"), kLabelDimming);
  return true;
}

core::Status VolumeRenderer::begin_tiled(int width, int height) {
  if (!tiled_fb_ || tiled_width_ != width || tiled_height_ != height) {
    tiled_color_ = gpu::Texture::create(GL_TEXTURE_2D);
    glTextureStorage2D(tiled_color_.id(), 1, GL_RGBA8, width, height);
    tiled_fb_ = gpu::Framebuffer::create();
    glNamedFramebufferTexture(tiled_fb_.id(), GL_COLOR_ATTACHMENT0, tiled_color_.id(), 0);
    if (glCheckNamedFramebufferStatus(tiled_fb_.id(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      gpu::take_gl_error();
      tiled_fb_ = {};
      return core::make_error(core::ErrorCode::kGpu, "tiled frame target is incomplete");
    }
    tiled_width_ = width;
    tiled_height_ = height;
  }
  static constexpr GLfloat kBlack[4] = {0.0f, 0.0f, 0.0f, 1.0f};
  glClearNamedFramebufferfv(tiled_fb_.id(), GL_COLOR, 0, kBlack);
  tiled_cast_ = 0;
  tiled_reused_ = 0;
  return {};
}

void VolumeRenderer::blit_tile(int x, int y) {
  if (last_targets_ == nullptr) return;
  const Targets& t = *last_targets_;
  glBlitNamedFramebuffer(t.output_fb.id(), tiled_fb_.id(), 0, 0, t.width, t.height, x, y, x + t.width, y + t.height,
                         GL_COLOR_BUFFER_BIT, GL_NEAREST);
  tiled_cast_ += counts_.layers_cast;
  tiled_reused_ += counts_.layers_reused;
}

void VolumeRenderer::blit_tile_from(GLuint framebuffer, int width, int height, int x, int y, int layers_cast,
                                    int layers_reused) {
  glBlitNamedFramebuffer(framebuffer, tiled_fb_.id(), 0, 0, width, height, x, y, x + width, y + height,
                         GL_COLOR_BUFFER_BIT, GL_NEAREST);
  tiled_cast_ += layers_cast;
  tiled_reused_ += layers_reused;
}

void VolumeRenderer::end_tiled() {
  output_framebuffer_ = tiled_fb_.id();
  counts_.layers_cast = tiled_cast_;
  counts_.layers_reused = tiled_reused_;
}

OccupancyCache::Entry* VolumeRenderer::fill_occupancy(const FrameSetup& f, const std::vector<ChannelTexture>& textures,
                                                      int first, int count) {
  if (textures.empty() || count <= 0) return nullptr;
  OccupancyInputs inputs;
  for (int i = first; i < first + count; ++i) {
    const auto channel = static_cast<std::size_t>(f.cast_channels[static_cast<std::size_t>(i)]);
    inputs.add(textures[channel].revision, f.channel_block[static_cast<std::size_t>(i)]);
  }
  inputs.finest_um = std::min(f.spacing.x, std::min(f.spacing.y, f.spacing.z));
  inputs.step_um = f.step_um;
  if (OccupancyCache::Entry* kept = occupancy_.find(inputs)) return kept;
  OccupancyCache::Entry& e = occupancy_.rebuild(inputs);
  const ChannelTexture& any = textures.front();
  reset_occupancy(e.grid, any.brick_dims, any.brick_size);
  for (int i = first; i < first + count; ++i) {
    const auto channel = static_cast<std::size_t>(f.cast_channels[static_cast<std::size_t>(i)]);
    mark_visible(e.grid, f.channel_block[static_cast<std::size_t>(i)], textures[channel].brick_min_max);
  }
  fit_cells_to_step(e.grid, skip_rule_, inputs.finest_um, f.step_um, occupancy_scratch_);
  const std::size_t cells = e.grid.cells.size();
  const auto occupied = static_cast<std::size_t>(std::count(e.grid.cells.begin(), e.grid.cells.end(), 1));
  e.skip = worth_skipping(skip_rule_, cells - occupied, cells);
  return &e;
}

void VolumeRenderer::read_last_float_red(std::vector<float>& out) {
  out.clear();
  if (last_targets_ == nullptr) return;
  const Targets& t = *last_targets_;
  out.resize(static_cast<std::size_t>(t.width) * static_cast<std::size_t>(t.height));
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glGetTextureImage(last_view_image_, 0, GL_RED, GL_FLOAT, static_cast<GLsizei>(out.size() * sizeof(float)), out.data());
}

core::Status VolumeRenderer::read_last_view_image(std::vector<float>& out) {
  out.clear();
  if (last_targets_ == nullptr) return core::make_error(core::ErrorCode::kInternal, "nothing drawn yet");
  Targets& t = *last_targets_;
  // The finish pass writes RGBA8 over the background; the same 2D pass into a float target keeps
  // the toned colour unclamped. The group target is free between draws (cleared before each use).
  if (!t.group) {
    auto made = make_float_target(t.width, t.height);
    if (!made) return made.error();
    t.group = std::make_unique<FloatTarget>(std::move(made.value()));
  }
  glViewport(0, 0, t.width, t.height);
  glDisable(GL_BLEND);
  glDisable(GL_DEPTH_TEST);
  glBindVertexArray(empty_vao_.id());
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, t.group->framebuffer.id());
  core::Status status = compose(t, last_view_image_, last_view_tone_);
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
  glGetTextureImage(t.group->texture.id(), 0, GL_RGBA, GL_FLOAT, static_cast<GLsizei>(out.size() * sizeof(float)),
                    out.data());
  if (const GLenum err = gpu::take_gl_error(); err != GL_NO_ERROR) return gpu_error("reading the view image failed", err);
  return {};
}

std::uint64_t VolumeRenderer::last_skipped_samples() {
  if (!skip_counter_) return 0;
  GLuint count = 0;
  glGetNamedBufferSubData(skip_counter_.id(), 0, sizeof count, &count);
  return count;
}

std::size_t VolumeRenderer::count_nonfinite_in_last_float_image() {
  if (last_targets_ == nullptr) return 0;
  const Targets& t = *last_targets_;
  float_scratch_.resize(static_cast<std::size_t>(t.width) * static_cast<std::size_t>(t.height) * 4u);
  glGetTextureImage(last_view_image_, 0, GL_RGBA, GL_FLOAT, static_cast<GLsizei>(float_scratch_.size() * sizeof(float)),
                    float_scratch_.data());
  std::size_t bad = 0;
  for (float v : float_scratch_) {
    if (!std::isfinite(v)) ++bad;
  }
  return bad;
}

}  // namespace fluocast::render
