#pragma once
// The GL side of one frame (SPEC §3/§4): ray-cast layer images (RGBA32F, cached per key in a
// LayerCache), the 2D passes that tone-map them into group and view images, the overlay pass,
// and the finish pass into an RGBA8 target that readback copies from. Owns the programs' uniform buffer, the empty vertex
// array of the fullscreen triangle and a few render targets by size (so sessions of different
// sizes served round-robin do not reallocate every frame). GL thread only.
#include <array>
#include <cstdint>
#include <list>
#include <memory>
#include <vector>

#include "core/result.hpp"
#include "gpu/gl_objects.hpp"
#include "gpu/shader_library.hpp"
#include "render/frame_setup.hpp"
#include "render/image_passes.hpp"
#include "render/layer_cache.hpp"
#include "render/occupancy_grid.hpp"
#include "render/occupancy_texture.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {

// What is drawn over one channel (GL names owned elsewhere; 0 = none). Selection masks are R8
// (u in [0,1], segment::MaskVolume), tinted in the channel's complementary hue (SPEC §6).
struct OverlayTextures {
  GLuint selection_mask = 0;
  // Labels (SPEC §7): R32UI compact IDs (nearest, 0 = background) and a GL_TEXTURE_BUFFER of
  // RGBA8 colours indexed by ID; drawn for FrameSetup::label_block's channel.
  GLuint labels = 0;
  GLuint label_colors = 0;
};

class VolumeRenderer {
 public:
  // Compiles the default variants up front so a broken shader fails start-up, not the first frame.
  struct Options {
    // Occupancy-grid skipping (exact: same image). On a software rasterizer (llvmpipe) the grid's
    // cells are merged until one spans two samples, and a pass skips only where enough of that
    // grid is empty (occupancy_grid.hpp, SkipRule): there the per-sample check costs about a
    // sample (SIMD lanes run both sides of a branch). GPUs (and count_skipped_samples, for tests)
    // read the fine grid and skip wherever a cell is empty.
    bool skip_empty_space = true;
    bool count_skipped_samples = false;  // tests: an atomic counter in the shader, read back per frame
    // Ray-caster variants without the transfer-function features no channel of a pass uses
    // (frame_setup.hpp TfSpecialization; exact: same image). Off only to test and measure them.
    bool specialize_transfer_function = true;
    std::size_t layer_cache_bytes = 256u << 20;  // float layer images kept between frames
  };
  // What the last draw did (RenderStats counters).
  struct DrawCounts {
    int layers_cast = 0;    // ray-cast passes run (layers and the overlay pass)
    int layers_reused = 0;  // cached layer images used instead
    int specialized_casts = 0;  // casts by a variant that leaves out at least one TF feature
  };
  static core::Result<std::unique_ptr<VolumeRenderer>> create(gpu::ShaderLibrary& shaders, Options options);

  // Renders `frame` with the channel textures (indexed by timepoint channel); on success the
  // RGBA8 image is in output_framebuffer(), bottom row first. With frame.overlays, `overlays`
  // holds the GL textures drawn over the channels (indexed by timepoint channel, owned by the
  // caller and alive during the call). `key` and `timepoint` identify the cached layer images
  // (different keys never share them).
  // `view` (0..3) is the view of a tiled frame: each view of a key caches its own layer images.
  core::Status draw(std::uint64_t key, const std::shared_ptr<const core::Timepoint>& timepoint, const FrameSetup& frame,
                    const std::vector<ChannelTexture>& textures, const std::vector<OverlayTextures>& overlays = {},
                    int view = 0);
  // Without a key (tests, one-off draws): never reuses a cached layer image.
  core::Status draw(const FrameSetup& frame, const std::vector<ChannelTexture>& textures,
                    const std::vector<OverlayTextures>& overlays = {}) {
    return draw(kUncachedKey, nullptr, frame, textures, overlays);
  }
  static constexpr std::uint64_t kUncachedKey = ~std::uint64_t{0};
  // Whether MIP of block channels [first, first + count) may take the maximum of the sample value
  // and apply the transfer function once (t non-decreasing in x, no overlays): the MIP_OF_VALUE
  // variant, whose maximum is also refined around its best sample (the bricked path's too).
  static bool mip_of_value_exact(const FrameSetup& f, int first, int count);
  const DrawCounts& last_counts() const { return counts_; }
  const OccupancyCounts& occupancy_counts() const { return occupancy_.counts(); }  // since creation
  // Tiled frames (several views): after each view's draw, blit_tile copies its RGBA8 output into a
  // width x height target at (x, y) (GL order); end_tiled makes that target the output.
  core::Status begin_tiled(int width, int height);
  void blit_tile(int x, int y);
  // The same for a view drawn elsewhere (the bricked path): its RGBA8 `framebuffer` of width x height,
  // with that view's layer counts.
  void blit_tile_from(GLuint framebuffer, int width, int height, int x, int y, int layers_cast = 0,
                      int layers_reused = 0);
  void end_tiled();
  void forget(std::uint64_t key);  // every view's layers
  std::size_t layer_cache_bytes() const { return layers_.bytes(); }
  // The red channel of the last draw's float image (raw projections), rows bottom-up.
  void read_last_float_red(std::vector<float>& out);
  // The last draw's view image after the view-level 2D tone (premultiplied RGBA floats, rows
  // bottom-up), before the background and the shading/shadow overlays: the tone-mapped
  // brightness of a stroke's weight map (segment/weight_map.hpp). Synchronous readback.
  core::Status read_last_view_image(std::vector<float>& out);
  // Samples skipped in the last draw (0 unless count_skipped_samples).
  std::uint64_t last_skipped_samples();
  GLuint output_framebuffer() const { return output_framebuffer_; }
  // NaN/Inf values in the float image of the last draw (a synchronous readback: tests only).
  std::size_t count_nonfinite_in_last_float_image();

  std::size_t target_count() const { return targets_.size(); }

 private:
  static constexpr int kShadowLevel = ImagePasses::kShadowLevel;
  struct Targets {
    int width = 0;
    int height = 0;
    gpu::Texture color_f32;  // the view image
    gpu::Framebuffer volume_fb;
    gpu::Texture color_u8;
    gpu::Framebuffer output_fb;
    std::unique_ptr<FloatTarget> group;  // group image (groups of several layers with a tone)
    ImagePasses::Pyramid pyramid;                          // equalization (allocated on first use)
    std::array<FloatTarget, kShadowLevel> aux_pyramid;    // shadow blur (allocated on first use)
  };
  VolumeRenderer(gpu::ShaderLibrary& shaders, Options options)
      : shaders_(shaders), options_(options), layers_(options.layer_cache_bytes) {}
  core::Status cast(const FrameSetup& f, const std::vector<ChannelTexture>& textures,
                    const std::vector<OverlayTextures>& overlays, GLuint framebuffer, int first, int count, bool aux);
  // Draws `source` through a 2D pass (tone = 1/gamma, f(L), equalization) into the bound target.
  // colormap != 0: `source` is a colour-mapped MIP layer (compose program only).
  core::Status compose(Targets& t, GLuint source, glm::vec3 tone, const gpu::ShaderProgram& program, int colormap = 0);
  // The same through the compose program for `tone`.
  core::Status compose(Targets& t, GLuint source, glm::vec3 tone, int colormap = 0);
  void set_blend(core::ChannelMix mix);
  void set_cast_uniforms(const gpu::ShaderProgram& program, const FrameSetup& f);
  core::Result<Targets*> targets_for(int width, int height);
  core::Result<const gpu::ShaderProgram*> raycast_program(bool mip, bool gradients, bool raw = false,
                                                          bool overlays = false, bool labels = false, bool aux = false,
                                                          bool mip_of_value = false, bool one_channel = false,
                                                          unsigned tf_bits = 0, bool skip = false);
  core::Result<const gpu::ShaderProgram*> compile_raycast(bool mip, bool gradients, bool raw, bool overlays,
                                                          bool labels, bool aux, bool mip_of_value, bool one_channel,
                                                          unsigned tf_bits, bool skip);
  // Binds the label texture and colours; false when the caller has none for the frame's channel.
  bool bind_labels(const gpu::ShaderProgram& program, const FrameSetup& frame,
                   const std::vector<OverlayTextures>& overlays);
  void bind_overlays(const gpu::ShaderProgram& program, const FrameSetup& frame,
                     const std::vector<OverlayTextures>& overlays);

  gpu::ShaderLibrary& shaders_;
  Options options_;
  SkipRule skip_rule_;  // see Options::skip_empty_space
  // Compiled variants by (mip, gradients, raw, overlays, labels, aux, mip_of_value, one_channel) bits
  // and the TfSpecialization bits above them (a bounded table: 2^13 entries, filled on first use),
  // and the finish program, looked up once: assembling a ProgramDesc per frame would allocate on the
  // hot path.
  static constexpr std::size_t kRaycastVariants = std::size_t{512} << kTfSpecializationBits;
  std::vector<const gpu::ShaderProgram*> raycast_programs_ = std::vector<const gpu::ShaderProgram*>(kRaycastVariants, nullptr);
  ImagePasses passes_;  // the 2D passes (compose, finish, pyramids)
  LayerCache layers_;
  gpu::Texture tiled_color_;
  gpu::Framebuffer tiled_fb_;
  int tiled_width_ = 0;
  int tiled_height_ = 0;
  int tiled_cast_ = 0;
  int tiled_reused_ = 0;
  std::uint64_t frame_number_ = 0;
  DrawCounts counts_;
  gpu::Buffer skip_counter_;
  OccupancyCache occupancy_;
  std::vector<std::uint8_t> occupancy_scratch_;  // merging cells (capacity kept)
  // The occupancy grid of block channels [first, first + count) for this frame's TFs (cells fitted
  // to the step under the skip rule): a cached one built from the same inputs, or a new one; its
  // `skip` says whether the pass should skip over it. Null without textures or channels.
  OccupancyCache::Entry* fill_occupancy(const FrameSetup& frame, const std::vector<ChannelTexture>& textures, int first,
                                        int count);
  gpu::VertexArray empty_vao_;
  gpu::Buffer channel_ubo_;
  gpu::Sampler volume_sampler_;
  std::list<Targets> targets_;  // most recently used first
  GLuint output_framebuffer_ = 0;
  Targets* last_targets_ = nullptr;
  // The last draw's view image: its target's, or a cached layer image that is the view image (valid
  // until the next draw or forget: the layer cache keeps the current frame's images).
  GLuint last_view_image_ = 0;
  std::uint64_t last_key_ = kUncachedKey;
  glm::vec3 last_view_tone_{1.0f, 1.0f, 0.0f};  // the view tone the last draw's finish pass applied
  std::vector<float> float_scratch_;
};

}  // namespace fluocast::render
