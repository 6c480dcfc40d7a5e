// Ray-caster specializations (issue #4 point 12): the TF_* variants leave out the transfer-function
// features no channel of a pass uses (frame_setup.hpp TfSpecialization). They must give the same
// image as the generic variant byte for byte, in every mode and mix, with every feature toggled on
// one channel at a time (which drops that feature's bit for the passes casting that channel).
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/demo_dataset.hpp"
#include "gpu/egl_context.hpp"
#include "gpu/shader_library.hpp"
#include "render/default_scene.hpp"
#include "render/frame_setup.hpp"
#include "render/volume_renderer.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {
namespace {

class SpecializationGl : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto ctx = gpu::EglContext::create();
    ASSERT_TRUE(ctx.ok()) << ctx.error().message;
    context_ = std::move(*ctx);
    shaders_ = std::make_unique<gpu::ShaderLibrary>();
    auto specialized = VolumeRenderer::create(*shaders_, {});
    ASSERT_TRUE(specialized.ok()) << specialized.error().message;
    specialized_ = std::move(*specialized);
    VolumeRenderer::Options generic_options;
    generic_options.specialize_transfer_function = false;
    auto generic = VolumeRenderer::create(*shaders_, generic_options);
    ASSERT_TRUE(generic.ok()) << generic.error().message;
    generic_ = std::move(*generic);
    cache_ = std::make_unique<VolumeTextureCache>(0);
  }
  static void TearDownTestSuite() {
    cache_.reset();
    generic_.reset();
    specialized_.reset();
    shaders_.reset();
    context_.reset();
  }
  void SetUp() override { ASSERT_NE(specialized_, nullptr); }
  void TearDown() override { EXPECT_EQ(gpu::take_gl_error(), static_cast<GLenum>(GL_NO_ERROR)); }

  static std::vector<std::uint8_t> draw(VolumeRenderer& renderer, const FrameSetup& frame,
                                        const std::vector<ChannelTexture>& textures) {
    auto drawn = renderer.draw(frame, textures);
    EXPECT_TRUE(drawn.ok()) << (drawn.ok() ? "" : drawn.error().message);
    std::vector<std::uint8_t> rgba(static_cast<std::size_t>(frame.width) * frame.height * 4);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, renderer.output_framebuffer());
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, frame.width, frame.height, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    return rgba;
  }

  static inline std::unique_ptr<gpu::EglContext> context_;
  static inline std::unique_ptr<gpu::ShaderLibrary> shaders_;
  static inline std::unique_ptr<VolumeRenderer> specialized_;
  static inline std::unique_ptr<VolumeRenderer> generic_;
  static inline std::unique_ptr<VolumeTextureCache> cache_;
};

struct Feature {
  std::string name;
  std::function<void(core::ChannelParams&)> turn_on;
};

TEST_F(SpecializationGl, EverySpecializedVariantDrawsTheGenericImage) {
  core::DemoOptions demo;
  demo.dims = {32, 32, 8};
  auto dataset = core::make_demo_dataset(demo);
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  auto textures = cache_->textures(tp.value());
  ASSERT_TRUE(textures.ok());
  const std::vector<Feature> features = {
      {"defaults", [](core::ChannelParams&) {}},
      {"thresholds",
       [](core::ChannelParams& c) {
         c.low_threshold = 0.2f;
         c.high_threshold = 0.7f;
         c.soft_threshold = 0.05f;
       }},
      {"invert", [](core::ChannelParams& c) { c.invert = true; }},
      {"boundary", [](core::ChannelParams& c) { c.boundary_low = 0.02f; }},
      {"gamma", [](core::ChannelParams& c) { c.gamma = 2.2f; }},
      {"alpha power", [](core::ChannelParams& c) { c.alpha_power = 2.0f; }},
      {"shading", [](core::ChannelParams& c) { c.shading = true; }},
  };
  int compared = 0;
  for (core::RenderMode mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    for (core::ChannelMix mix : {core::ChannelMix::kDepth, core::ChannelMix::kComposite}) {
      for (const Feature& feature : features) {
        core::Scene scene = make_default_scene(dataset->info(), 1.0);
        core::orbit(scene.view.camera, 0.5, 0.4);
        scene.view.mode = mode;
        scene.view.channel_mix = mix;
        for (auto& c : scene.channels) c.offset_low = 0.05f;  // a ramp that starts above 0, as in the bench
        feature.turn_on(scene.channels.at(1));
        auto frame = make_frame_setup(tp.value().get(), scene, 40, 40);
        ASSERT_TRUE(frame.ok()) << frame.error().message;
        const auto specialized = draw(*specialized_, *frame, *textures.value());
        const int specialized_casts = specialized_->last_counts().specialized_casts;
        const auto generic = draw(*generic_, *frame, *textures.value());
        EXPECT_EQ(generic_->last_counts().specialized_casts, 0);
        const std::string what = std::string(mode == core::RenderMode::kMip ? "mip" : "dvr") +
                                 (mix == core::ChannelMix::kDepth ? " depth " : " composite ") + feature.name;
        EXPECT_EQ(specialized, generic) << what;
        // One feature on one channel leaves the other bits (and, composited, the other channels'
        // passes) specialized: every cast still leaves something out.
        EXPECT_EQ(specialized_casts, specialized_->last_counts().layers_cast) << what;
        EXPECT_GT(specialized_casts, 0) << what;
        std::printf("[specialize] %s: %d of %d casts specialized\n", what.c_str(), specialized_casts,
                    specialized_->last_counts().layers_cast);
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, 28);
}

// Every feature on at once (on every channel): nothing can be left out, so no cast is specialized.
TEST_F(SpecializationGl, NothingIsLeftOutWhenEveryFeatureIsOn) {
  core::DemoOptions demo;
  demo.dims = {16, 16, 4};
  auto dataset = core::make_demo_dataset(demo);
  auto tp = dataset->timepoint(0);
  ASSERT_TRUE(tp.ok());
  auto textures = cache_->textures(tp.value());
  ASSERT_TRUE(textures.ok());
  core::Scene scene = make_default_scene(dataset->info(), 1.0);
  for (auto& c : scene.channels) {
    c.low_threshold = 0.1f;
    c.boundary_low = 0.02f;
    c.gamma = 2.0f;
    c.alpha_power = 2.0f;
    c.shading = true;
  }
  auto frame = make_frame_setup(tp.value().get(), scene, 16, 16);
  ASSERT_TRUE(frame.ok());
  const auto specialized = draw(*specialized_, *frame, *textures.value());
  EXPECT_EQ(specialized_->last_counts().specialized_casts, 0);
  EXPECT_GT(specialized_->last_counts().layers_cast, 0);
  EXPECT_EQ(specialized, draw(*generic_, *frame, *textures.value()));
}

}  // namespace
}  // namespace fluocast::render
