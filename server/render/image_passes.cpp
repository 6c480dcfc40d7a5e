#include "render/image_passes.hpp"

#include <algorithm>

#include <glm/gtc/type_ptr.hpp>

namespace fluocast::render {

namespace {

core::Result<const gpu::ShaderProgram*> image_program(gpu::ShaderLibrary& shaders, const char* fragment,
                                                      bool equalize = false, bool overlays = false) {
  gpu::ProgramDesc desc;
  desc.stages = {{GL_VERTEX_SHADER, "fullscreen.vert.glsl"}, {GL_FRAGMENT_SHADER, fragment}};
  if (equalize) desc.defines.push_back("EQUALIZE");
  if (overlays) desc.defines.push_back("OVERLAYS");
  return shaders.program(desc);
}

}  // namespace

core::Result<ImagePasses> ImagePasses::create(gpu::ShaderLibrary& shaders) {
  ImagePasses p;
  p.shaders_ = &shaders;
  auto downsample = image_program(shaders, "downsample.frag.glsl");
  if (!downsample) return downsample.error();
  p.downsample_ = downsample.value();
  for (Pass pass : {Pass::kCompose, Pass::kFinish}) {
    if (auto made = p.program(pass, glm::vec3(1.0f, 1.0f, 0.0f)); !made) return made.error();
  }
  p.sampler_ = gpu::Sampler::create();
  glSamplerParameteri(p.sampler_.id(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glSamplerParameteri(p.sampler_.id(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glSamplerParameteri(p.sampler_.id(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glSamplerParameteri(p.sampler_.id(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return p;
}

core::Result<const gpu::ShaderProgram*> ImagePasses::program(Pass pass, glm::vec3 tone, bool overlays) {
  const bool equalize = tone.z > 0.0f;  // image2d.glsl's condition
  overlays = overlays && pass == Pass::kFinish;
  const gpu::ShaderProgram*& slot = pass == Pass::kCompose ? compose_[equalize ? 1 : 0]
                                                           : finish_[(equalize ? 1 : 0) + (overlays ? 2 : 0)];
  if (slot != nullptr) return slot;
  auto made = image_program(*shaders_, pass == Pass::kCompose ? "compose.frag.glsl" : "finish.frag.glsl", equalize,
                            overlays);
  if (made) slot = made.value();
  return made;
}

core::Status ImagePasses::build_pyramid(GLuint source, int width, int height, FloatTarget* pyramid, int levels) const {
  const gpu::ShaderProgram& dp = *downsample_;
  glDisable(GL_BLEND);
  glUseProgram(dp.id());
  glProgramUniform1i(dp.id(), dp.uniform("u_source"), 0);
  glBindSampler(0, 0);
  GLuint from = source;
  for (int level = 1; level <= levels; ++level) {
    const int w = std::max(1, width >> level);
    const int h = std::max(1, height >> level);
    FloatTarget& t = pyramid[level - 1];
    if (t.width != w || t.height != h) {
      auto made = make_float_target(w, h);
      if (!made) return made.error();
      t = std::move(made.value());
    }
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, t.framebuffer.id());
    glViewport(0, 0, w, h);
    glBindTextureUnit(0, from);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    from = t.texture.id();
  }
  glBindTextureUnit(0, 0);
  return {};
}

core::Status ImagePasses::draw(GLuint source, int width, int height, glm::vec3 tone, const gpu::ShaderProgram& program,
                               Pyramid& pyramid, int colormap) const {
  // The destination framebuffer and blend state are set by the caller; equalization needs the
  // pyramid of the source, which is built first (it rebinds the framebuffer, so it is restored).
  if (tone.z > 0.0f) {
    GLint destination = 0;
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &destination);
    const bool blend = glIsEnabled(GL_BLEND) == GL_TRUE;
    if (auto s = build_pyramid(source, width, height, pyramid.data(), kEqualizeLevels); !s) return s;
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(destination));
    glViewport(0, 0, width, height);
    if (blend) glEnable(GL_BLEND);
  }
  const GLuint id = program.id();
  glUseProgram(id);
  glBindTextureUnit(0, source);
  glBindSampler(0, 0);
  glProgramUniform1i(id, program.uniform("u_image"), 0);
  if (tone.z > 0.0f) {
    static constexpr GLint kLevelUnits[kEqualizeLevels] = {1, 2, 3, 4, 5};
    glProgramUniform1iv(id, program.uniform("u_levels"), kEqualizeLevels, kLevelUnits);
    for (int i = 0; i < kEqualizeLevels; ++i) {
      glBindTextureUnit(static_cast<GLuint>(kLevelUnits[i]), pyramid[static_cast<std::size_t>(i)].texture.id());
      glBindSampler(static_cast<GLuint>(kLevelUnits[i]), sampler_.id());
    }
  }
  glProgramUniform3fv(id, program.uniform("u_tone"), 1, glm::value_ptr(tone));
  if (const GLint location = program.uniform("u_colormap"); location >= 0) glProgramUniform1i(id, location, colormap);
  glProgramUniform2f(id, program.uniform("u_size"), static_cast<float>(width), static_cast<float>(height));
  glDrawArrays(GL_TRIANGLES, 0, 3);
  return {};
}

void ImagePasses::bind_overlays(const gpu::ShaderProgram& fp, GLuint aux, GLuint blur, float shading, float shadow,
                                glm::vec2 shadow_direction, int width, int height) const {
  const bool overlays = aux != 0;
  glProgramUniform1f(fp.id(), fp.uniform("u_shading_overlay"), overlays ? shading : 0.0f);
  glProgramUniform1f(fp.id(), fp.uniform("u_shadow_overlay"), overlays ? shadow : 0.0f);
  const float offset_px = static_cast<float>(1 << kShadowLevel);
  const glm::vec2 offset = shadow_direction * offset_px / glm::vec2(width, height);
  glProgramUniform2fv(fp.id(), fp.uniform("u_shadow_offset"), 1, glm::value_ptr(offset));
  glProgramUniform1i(fp.id(), fp.uniform("u_aux"), 6);
  glProgramUniform1i(fp.id(), fp.uniform("u_aux_blur"), 7);
  glBindTextureUnit(6, aux);
  glBindSampler(6, 0);
  glBindTextureUnit(7, overlays && shadow > 0.0f ? blur : 0);
  glBindSampler(7, sampler_.id());
}

}  // namespace fluocast::render
