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

  enum class Pass { kCompose, kFinish };
  // Compiles the downsample program and the compose and finish programs without equalization
  // or overlays (the variants most frames use); the others are compiled on first use.
  static core::Result<ImagePasses> create(gpu::ShaderLibrary& shaders);

  // The program of `pass` for `tone` and, for the finish pass, whether it draws the overlays:
  // each leaves out the code of what it does not draw (equalization when tone.z is 0, overlays),
  // which llvmpipe would otherwise run for every pixel, so the image is the same either way.
  core::Result<const gpu::ShaderProgram*> program(Pass pass, glm::vec3 tone, bool overlays = false);
  // Builds `levels` levels of `source` (width x height) into `pyramid[0..levels)`, allocating them
  // for this size once. Leaves blending off and the level framebuffer bound.
  core::Status build_pyramid(GLuint source, int width, int height, FloatTarget* pyramid, int levels) const;
  // Draws `source` (width x height) through `program` with `tone` (1/gamma, f(L), equalization)
  // into the bound framebuffer with the caller's blend state. Equalization (tone.z > 0) first
  // builds kEqualizeLevels levels of `source` into `pyramid` (then restores the framebuffer,
  // viewport and blending). colormap != 0: `source` is a colour-mapped MIP layer (compose only).
  core::Status draw(GLuint source, int width, int height, glm::vec3 tone, const gpu::ShaderProgram& program,
                    Pyramid& pyramid, int colormap = 0) const;
  // Finish-pass uniforms of the SPEC §4 overlays on `finish` (a program with overlays): `aux` the
  // overlay-pass image, `blur` level kShadowLevel of its pyramid (unused without a shadow), on
  // units 6 and 7.
  void bind_overlays(const gpu::ShaderProgram& finish, GLuint aux, GLuint blur, float shading, float shadow,
                     glm::vec2 shadow_direction, int width, int height) const;
  // Whether a finish pass with these overlay strengths and overlay image draws overlays.
  static bool draws_overlays(GLuint aux, float shading, float shadow) {
    return aux != 0 && (shading > 0.0f || shadow > 0.0f);
  }

 private:
  gpu::ShaderLibrary* shaders_ = nullptr;
  // By pass: [equalize]; finish: [equalize + 2 * overlays].
  std::array<const gpu::ShaderProgram*, 2> compose_{};
  std::array<const gpu::ShaderProgram*, 4> finish_{};
  const gpu::ShaderProgram* downsample_ = nullptr;
  gpu::Sampler sampler_;  // bilinear, clamp to edge: pyramid levels
};

}  // namespace fluocast::render
