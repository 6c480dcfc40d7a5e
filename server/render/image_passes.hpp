#pragma once
// The SPEC §4 2D passes on float images that the whole-volume and the bricked renderer share, so
// both draw equalization and the overlays with the same programs and passes: the low-pass pyramid
// of an image (2x2 box means; equalization and the shadow blur) and one draw of an image through
// an image2d.glsl program (compose.frag.glsl or finish.frag.glsl). GL thread only.
#include <array>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "gpu/gl_objects.hpp"
#include "gpu/shader_library.hpp"
#include "render/layer_cache.hpp"

namespace fluocast::render {

class ImagePasses {
 public:
  static constexpr int kEqualizeLevels = 5;  // image2d.glsl u_levels
  static constexpr int kShadowLevel = 2;     // blur of the shadow overlay: 4x4 pixel means
  using Pyramid = std::array<FloatTarget, kEqualizeLevels>;

  // Compiles the compose, finish and downsample programs.
  static core::Result<ImagePasses> create(gpu::ShaderLibrary& shaders);

  const gpu::ShaderProgram& compose_program() const { return *compose_; }
  const gpu::ShaderProgram& finish_program() const { return *finish_; }
  // Builds `levels` levels of `source` (width x height) into `pyramid[0..levels)`, allocating them
  // for this size once. Leaves blending off and the level framebuffer bound.
  core::Status build_pyramid(GLuint source, int width, int height, FloatTarget* pyramid, int levels) const;
  // Draws `source` (width x height) through `program` with `tone` (1/gamma, f(L), equalization)
  // into the bound framebuffer with the caller's blend state. Equalization (tone.z > 0) first
  // builds kEqualizeLevels levels of `source` into `pyramid` (then restores the framebuffer,
  // viewport and blending). colormap != 0: `source` is a colour-mapped MIP layer (compose only).
  core::Status draw(GLuint source, int width, int height, glm::vec3 tone, const gpu::ShaderProgram& program,
                    Pyramid& pyramid, int colormap = 0) const;
  // Finish-pass uniforms of the SPEC §4 overlays: `aux` the overlay-pass image (0: no overlays),
  // `blur` level kShadowLevel of its pyramid (0 without a shadow), on units 6 and 7.
  void bind_overlays(GLuint aux, GLuint blur, float shading, float shadow, glm::vec2 shadow_direction, int width,
                     int height) const;

 private:
  const gpu::ShaderProgram* compose_ = nullptr;
  const gpu::ShaderProgram* finish_ = nullptr;
  const gpu::ShaderProgram* downsample_ = nullptr;
  gpu::Sampler sampler_;  // bilinear, clamp to edge: pyramid levels
};

}  // namespace fluocast::render
