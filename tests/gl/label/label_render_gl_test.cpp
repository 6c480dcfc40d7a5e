// Labels in the ray caster (SPEC §7, issue #8) against the CPU twin label::colorize(): colour of
// the ID x its normalized intensity. A one-slice volume seen from the top with one pixel per voxel
// makes every ray see exactly one voxel, so DVR-free MIP and the twin must agree per pixel; then
// the highlight (one ID bright, the others dimmed), MIP + shading, DVR and the frame without labels.
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "core/dataset.hpp"
#include "gpu/egl_context.hpp"
#include "gpu/shader_library.hpp"
#include "label/components.hpp"
#include "label/label_textures.hpp"
#include "label/palette.hpp"
#include "render/default_scene.hpp"
#include "render/frame_setup.hpp"
#include "render/volume_renderer.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::label {
namespace {

constexpr glm::ivec3 kDims{24, 16, 1};

struct Scene {
  std::shared_ptr<core::Timepoint> timepoint;
  LabelVolume labels;
  ColorTable colors;
  std::vector<Rgb8> lookup;
};

// Four rectangles of labels (one touching the border) over an intensity ramp, background 0.
Scene make_scene() {
  Scene s;
  auto volume = std::make_shared<core::Volume>(kDims, core::DataType::kU8, glm::dvec3(1.0));
  s.labels = LabelVolume(kDims, glm::dvec3(1.0));
  auto v = volume->as<std::uint8_t>();
  for (int y = 0; y < kDims.y; ++y)
    for (int x = 0; x < kDims.x; ++x) {
      const std::size_t i = s.labels.index(x, y, 0);
      v[i] = static_cast<std::uint8_t>(60 + (x * 7 + y * 5) % 190);
      std::uint32_t id = 0;
      if (x >= 1 && x < 9 && y >= 1 && y < 7) id = 1;
      if (x >= 9 && x < 17 && y >= 1 && y < 9) id = 2;  // touches 1
      if (x >= 3 && x < 12 && y >= 9 && y < 15) id = 3;
      if (x >= 18 && y >= 4) id = 4;
      s.labels.ids[i] = id;
    }
  volume->compute_range();
  s.timepoint = std::make_shared<core::Timepoint>();
  s.timepoint->channels.push_back(volume);
  s.colors = assign_colors(s.labels, 3).value();
  s.lookup = dense_color_lookup(s.colors).value();
  return s;
}

class LabelRenderGl : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto ctx = gpu::EglContext::create();
    ASSERT_TRUE(ctx.ok()) << ctx.error().message;
    context_ = std::move(*ctx);
    shaders_ = std::make_unique<gpu::ShaderLibrary>();
    auto renderer = render::VolumeRenderer::create(*shaders_, {});
    ASSERT_TRUE(renderer.ok()) << renderer.error().message;
    renderer_ = std::move(*renderer);
    cache_ = std::make_unique<render::VolumeTextureCache>(0);
  }
  static void TearDownTestSuite() {
    cache_.reset();
    renderer_.reset();
    shaders_.reset();
    context_.reset();
  }
  void SetUp() override { ASSERT_NE(renderer_, nullptr); }
  void TearDown() override { EXPECT_EQ(gpu::take_gl_error(), static_cast<GLenum>(GL_NO_ERROR)); }

  static core::Scene top_view(const core::DatasetInfo& info, core::RenderMode mode) {
    core::Scene scene = render::make_default_scene(info, double(kDims.x) / kDims.y);
    scene.view.camera.ortho_height_um = render::dataset_extent_um(info).y;  // one pixel per voxel
    scene.view.mode = mode;
    return scene;
  }

  // RGB of the drawn image, rows top-down like the volume's y (the top view looks down z with -y up).
  static std::vector<std::uint8_t> draw(const render::FrameSetup& frame, const std::vector<render::OverlayTextures>& overlays,
                                        const std::shared_ptr<const core::Timepoint>& tp) {
    auto textures = cache_->textures(tp);
    EXPECT_TRUE(textures.ok());
    auto drawn = renderer_->draw(frame, *textures.value(), overlays);
    EXPECT_TRUE(drawn.ok()) << (drawn.ok() ? "" : drawn.error().message);
    std::vector<std::uint8_t> rgba(static_cast<std::size_t>(frame.width) * frame.height * 4);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, renderer_->output_framebuffer());
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, frame.width, frame.height, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    std::vector<std::uint8_t> rgb(static_cast<std::size_t>(frame.width) * frame.height * 3);
    for (int row = 0; row < frame.height; ++row) {
      const int y = frame.height - 1 - row;  // GL's bottom row is the largest y
      for (int x = 0; x < frame.width; ++x)
        for (int k = 0; k < 3; ++k)
          rgb[(static_cast<std::size_t>(y) * frame.width + x) * 3 + k] =
              rgba[(static_cast<std::size_t>(row) * frame.width + x) * 4 + k];
    }
    return rgb;
  }

  static inline std::unique_ptr<gpu::EglContext> context_;
  static inline std::unique_ptr<gpu::ShaderLibrary> shaders_;
  static inline std::unique_ptr<render::VolumeRenderer> renderer_;
  static inline std::unique_ptr<render::VolumeTextureCache> cache_;
};

core::DatasetInfo info_of(const Scene& s) {
  core::DatasetInfo info;
  info.dims = kDims;
  info.voxel_size_um = glm::dvec3(1.0);
  info.channel_count = 1;
  info.timepoint_count = 1;
  info.type = core::DataType::kU8;
  info.channels.resize(1);
  (void)s;
  return info;
}

int max_difference(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  int worst = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) worst = std::max(worst, std::abs(int(a[i]) - int(b[i])));
  return a.size() == b.size() ? worst : 255;
}

TEST_F(LabelRenderGl, MipMatchesColorizeAndHighlightDimsTheOthers) {
  const Scene s = make_scene();
  auto textures = LabelTextures::upload(s.labels, s.lookup);
  ASSERT_TRUE(textures.ok()) << textures.error().message;
  std::vector<render::OverlayTextures> overlays(1);
  overlays[0].labels = textures->ids_texture();
  overlays[0].label_colors = textures->colors_texture();

  const core::DatasetInfo info = info_of(s);
  const core::Scene scene = top_view(info, core::RenderMode::kMip);
  auto plain = render::make_frame_setup(s.timepoint.get(), scene, kDims.x, kDims.y);
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  render::FrameSetup labelled = *plain;
  render::apply_label_overlay(labelled, 0, 0, false, 1);
  ASSERT_EQ(labelled.label_block, 0);

  const auto gpu = draw(labelled, overlays, s.timepoint);
  const auto twin = colorize(s.labels, s.colors, s.timepoint->channels[0].get()).value();
  const int diff = max_difference(gpu, twin);
  std::printf("[labels] MIP vs colorize(): max abs %d\n", diff);
  EXPECT_LE(diff, 2);

  // Highlight ID 2: it keeps its colour, every other label is dimmed by kLabelDimming.
  render::FrameSetup highlighted = *plain;
  render::apply_label_overlay(highlighted, 0, 2, false, 1);
  EXPECT_FALSE(highlighted == labelled);
  const auto gpu_highlight = draw(highlighted, overlays, s.timepoint);
  ColorTable dimmed = s.colors;
  for (auto& e : dimmed.entries) {
    if (e.id != 2) e.rgb = Rgb8(glm::vec3(e.rgb) * render::kLabelDimming + 0.5f);
  }
  const auto twin_highlight = colorize(s.labels, dimmed, s.timepoint->channels[0].get()).value();
  const int diff_highlight = max_difference(gpu_highlight, twin_highlight);
  std::printf("[labels] highlight vs twin: max abs %d\n", diff_highlight);
  EXPECT_LE(diff_highlight, 3);

  // Without label textures the frame is the plain one (same variant, same image).
  const auto gpu_plain = draw(*plain, {}, s.timepoint);
  const auto gpu_missing = draw(labelled, {}, s.timepoint);
  EXPECT_EQ(gpu_plain, gpu_missing);
  EXPECT_GT(max_difference(gpu_plain, gpu), 20) << "labels should change the picture";
}

TEST_F(LabelRenderGl, DvrAndShadedMipDrawOnlyLabelledVoxelsInTheirColours) {
  const Scene s = make_scene();
  auto textures = LabelTextures::upload(s.labels, s.lookup);
  ASSERT_TRUE(textures.ok());
  std::vector<render::OverlayTextures> overlays(1);
  overlays[0].labels = textures->ids_texture();
  overlays[0].label_colors = textures->colors_texture();
  const core::DatasetInfo info = info_of(s);
  for (const auto mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    auto frame = render::make_frame_setup(s.timepoint.get(), top_view(info, mode), kDims.x, kDims.y);
    ASSERT_TRUE(frame.ok());
    render::apply_label_overlay(*frame, 0, 0, mode == core::RenderMode::kMip, 1);
    const auto gpu = draw(*frame, overlays, s.timepoint);
    int hue_mismatch = 0;
    int background_lit = 0;
    for (std::size_t i = 0; i < s.labels.ids.size(); ++i) {
      const std::uint8_t* p = &gpu[3 * i];
      const std::uint32_t id = s.labels.ids[i];
      if (id == 0) {
        background_lit += (p[0] + p[1] + p[2]) > 0;
        continue;
      }
      // The pixel is a multiple of the label's colour: its largest channel is the colour's.
      const Rgb8 c = s.colors.color_of(id);
      const int want = c.r >= c.g && c.r >= c.b ? 0 : (c.g >= c.b ? 1 : 2);
      const int got = p[0] >= p[1] && p[0] >= p[2] ? 0 : (p[1] >= p[2] ? 1 : 2);
      hue_mismatch += want != got && (p[0] + p[1] + p[2]) > 30;
    }
    EXPECT_EQ(background_lit, 0) << (mode == core::RenderMode::kMip ? "mip" : "dvr");
    EXPECT_EQ(hue_mismatch, 0) << (mode == core::RenderMode::kMip ? "mip" : "dvr");
  }
}

TEST_F(LabelRenderGl, BadLabelTexturesAreRefused) {
  LabelVolume labels(glm::ivec3(4, 4, 1), glm::dvec3(1.0));
  labels.ids[3] = 9;  // no colour for ID 9
  std::vector<Rgb8> lookup(3, Rgb8(255));
  auto t = LabelTextures::upload(labels, lookup);
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error().code, core::ErrorCode::kInvalidArgument);
  LabelVolume broken;
  EXPECT_FALSE(LabelTextures::upload(broken, lookup).ok());
}

}  // namespace
}  // namespace fluocast::label
