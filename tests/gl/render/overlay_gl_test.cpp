// Selection overlays in the ray caster (SPEC §6: selected voxels in the channel's complementary
// hue) against the CPU twin: DVR and MIP, orthographic and perspective, depth and composite mixing,
// with hard (255) and partial (128) mask values. Frames without overlays keep the plain variant.
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/demo_dataset.hpp"
#include "gpu/egl_context.hpp"
#include "gpu/shader_library.hpp"
#include "reference/render/reference_raycaster.hpp"
#include "render/default_scene.hpp"
#include "render/frame_setup.hpp"
#include "render/volume_renderer.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {
namespace {

struct OverlayCase {
  std::string name;
  core::RenderMode mode = core::RenderMode::kDvr;
  core::Projection projection = core::Projection::kOrthographic;
  core::ChannelMix mix = core::ChannelMix::kDepth;
  double yaw = 0.0;
  double pitch = 0.0;
};

class OverlayGl : public ::testing::TestWithParam<OverlayCase> {
 protected:
  static void SetUpTestSuite() {
    auto ctx = gpu::EglContext::create();
    ASSERT_TRUE(ctx.ok()) << ctx.error().message;
    context_ = std::move(*ctx);
    shaders_ = std::make_unique<gpu::ShaderLibrary>();
    auto renderer = VolumeRenderer::create(*shaders_, {});
    ASSERT_TRUE(renderer.ok()) << renderer.error().message;
    renderer_ = std::move(*renderer);
    cache_ = std::make_unique<VolumeTextureCache>(0);
  }
  static void TearDownTestSuite() {
    cache_.reset();
    renderer_.reset();
    shaders_.reset();
    context_.reset();
  }
  void SetUp() override { ASSERT_NE(renderer_, nullptr); }
  void TearDown() override { EXPECT_EQ(gpu::take_gl_error(), static_cast<GLenum>(GL_NO_ERROR)); }

  // Draws and reads the RGBA8 image back (rows bottom-up, like the twin).
  static std::vector<std::uint8_t> draw(const FrameSetup& frame, const std::vector<ChannelTexture>& textures,
                                        const std::vector<OverlayTextures>& overlays) {
    auto drawn = renderer_->draw(frame, textures, overlays);
    EXPECT_TRUE(drawn.ok()) << (drawn.ok() ? "" : drawn.error().message);
    std::vector<std::uint8_t> rgba(static_cast<std::size_t>(frame.width) * frame.height * 4);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, renderer_->output_framebuffer());
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, frame.width, frame.height, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    return rgba;
  }

  static inline std::unique_ptr<gpu::EglContext> context_;
  static inline std::unique_ptr<gpu::ShaderLibrary> shaders_;
  static inline std::unique_ptr<VolumeRenderer> renderer_;
  static inline std::unique_ptr<VolumeTextureCache> cache_;
};

gpu::Texture upload_mask(const core::Volume& mask) {
  gpu::Texture t = gpu::Texture::create(GL_TEXTURE_3D);
  const glm::ivec3 d = mask.dims();
  glTextureStorage3D(t.id(), 1, GL_R8, d.x, d.y, d.z);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage3D(t.id(), 0, 0, 0, 0, d.x, d.y, d.z, GL_RED, GL_UNSIGNED_BYTE, mask.bytes().data());
  return t;
}

// A hard box of selected voxels, and (with `partial`) a half-selected slab beside it.
core::Volume make_mask(const core::Volume& like, glm::ivec3 lo, glm::ivec3 hi, bool partial) {
  core::Volume mask(like.dims(), core::DataType::kU8, like.spacing_um());
  auto m = mask.as<std::uint8_t>();
  const glm::ivec3 d = like.dims();
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x) {
        const bool in = x >= lo.x && x <= hi.x && y >= lo.y && y <= hi.y && z >= lo.z && z <= hi.z;
        if (in) m[mask.index(x, y, z)] = 255;
        else if (partial && x > hi.x && x <= hi.x + 6 && y >= lo.y && y <= hi.y) m[mask.index(x, y, z)] = 128;
      }
  return mask;
}

TEST_P(OverlayGl, TintMatchesTheCpuTwin) {
  const OverlayCase& c = GetParam();
  core::DemoOptions options;
  options.dims = {40, 40, 12};
  auto dataset = core::make_demo_dataset(options);
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  const int width = 56;
  const int height = 48;
  core::Scene scene = make_default_scene(dataset->info(), double(width) / height, core::StandardView::kTop, c.projection);
  scene.view.mode = c.mode;
  scene.view.channel_mix = c.mix;
  if (c.yaw != 0.0 || c.pitch != 0.0) core::orbit(scene.view.camera, c.yaw, c.pitch);

  const core::Volume& first = *tp.value()->channels.front();
  const core::Volume mask0 = make_mask(first, {6, 8, 0}, {22, 30, 11}, false);
  const core::Volume mask1 = make_mask(first, {14, 4, 3}, {26, 20, 8}, true);
  gpu::Texture t0 = upload_mask(mask0);
  gpu::Texture t1 = upload_mask(mask1);
  std::vector<OverlayTextures> overlays(tp.value()->channels.size());
  overlays[0].selection_mask = t0.id();
  overlays[1].selection_mask = t1.id();
  std::vector<bool> has_mask(tp.value()->channels.size(), false);
  has_mask[0] = has_mask[1] = true;

  auto textures = cache_->textures(tp.value());
  ASSERT_TRUE(textures.ok());
  auto plain = make_frame_setup(tp.value().get(), scene, width, height);
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  FrameSetup tinted = *plain;
  apply_overlays(tinted, has_mask, 7);
  ASSERT_TRUE(tinted.overlays);

  const auto gpu_tinted = draw(tinted, *textures.value(), overlays);
  const auto gpu_plain = draw(*plain, *textures.value(), {});
  reference::ReferenceOverlays ref_overlays;
  ref_overlays.selection_masks = {&mask0, &mask1, nullptr};
  ref_overlays.selection_masks.resize(tp.value()->channels.size(), nullptr);
  const auto cpu = reference::render_reference(*tp.value(), scene, width, height, &ref_overlays);

  const auto diff = reference::compare_rgba8(gpu_tinted, cpu.rgba);
  const auto change = reference::compare_rgba8(gpu_tinted, gpu_plain);
  std::printf("[overlay] %-24s vs twin: mean_abs %.3f max_abs %.0f psnr %.1f dB over8 %.4f | vs untinted over8 %.3f\n",
              c.name.c_str(), diff.mean_abs, diff.max_abs, diff.psnr_db, diff.fraction_over, change.fraction_over);
  EXPECT_GE(diff.psnr_db, 40.0);
  EXPECT_LE(diff.fraction_over, 0.002);
  EXPECT_LE(diff.mean_abs, 0.5);
  EXPECT_GE(change.fraction_over, 0.02) << "the selection should visibly change the image";
}

std::vector<OverlayCase> cases() {
  return {
      {.name = "dvr_ortho_top"},
      {.name = "dvr_perspective_oblique", .projection = core::Projection::kPerspective, .yaw = 0.7, .pitch = -0.5},
      {.name = "mip_ortho_oblique", .mode = core::RenderMode::kMip, .yaw = 0.4, .pitch = 0.6},
      {.name = "dvr_composite", .mix = core::ChannelMix::kComposite, .yaw = 0.3, .pitch = 0.7},
      {.name = "mip_layered", .mode = core::RenderMode::kMip, .mix = core::ChannelMix::kLayered, .yaw = 0.1},
  };
}

INSTANTIATE_TEST_SUITE_P(Render, OverlayGl, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<OverlayCase>& info) { return info.param.name; });

TEST(SelectionTint, IsTheComplementaryHueAndMatchesTheTwin) {
  const std::vector<glm::vec3> colors = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {0.2f, 0.7f, 0.4f},
                                         {1, 0.5f, 0}, {0.5f, 0.5f, 0.5f}, {0.3f, 0.1f, 0.9f}};
  for (const glm::vec3& c : colors) {
    const glm::vec3 tint = selection_tint(c);
    const glm::dvec3 twin = reference::reference_selection_tint(glm::dvec3(c));
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(tint[k], twin[k], 1e-5) << c.r << "," << c.g << "," << c.b;
  }
  EXPECT_EQ(selection_tint({1, 0, 0}), glm::vec3(0, 1, 1));  // red -> cyan
  EXPECT_EQ(selection_tint({0, 1, 0}), glm::vec3(1, 0, 1));  // green -> magenta
  EXPECT_EQ(selection_tint({0, 0, 1}), glm::vec3(1, 1, 0));  // blue -> yellow
}

TEST(ApplyOverlays, WithoutMasksTheFrameStaysAsItWas) {
  auto dataset = core::make_demo_dataset(core::DemoOptions{.dims = {16, 16, 8}});
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  const core::Scene scene = make_default_scene(dataset->info(), 1.0);
  auto frame = make_frame_setup(tp.value().get(), scene, 32, 32);
  ASSERT_TRUE(frame.ok());
  FrameSetup copy = *frame;
  apply_overlays(copy, std::vector<bool>(tp.value()->channels.size(), false), 3);
  EXPECT_TRUE(copy == *frame);
  EXPECT_FALSE(copy.overlays);
  std::vector<bool> one(tp.value()->channels.size(), false);
  one[1] = true;
  apply_overlays(copy, one, 3);
  EXPECT_TRUE(copy.overlays);
  EXPECT_FALSE(copy == *frame);
  EXPECT_EQ(copy.mask_slot[1], 0);
  EXPECT_EQ(copy.mask_slot[0], -1);
}

}  // namespace
}  // namespace fluocast::render
