#pragma once
// Renders volumes too large for one 3D texture or for the GPU budget: the volume is split into
// bricks (brick_layout.hpp) kept in a budget-bounded GPU LRU (brick_cache.hpp), and drawn with one
// pass per brick in front-to-back order (each pass covers only the brick's screen rectangle).
// Bricks that are empty under the frame's transfer functions are neither uploaded nor drawn. The
// image equals the unbricked ray caster's up to early ray termination (which stops per brick
// here) and float rounding. Measured choice over a one-pass page table: per-brick passes need no
// page-table indirection per sample, keep the existing sample positions exactly, and let the
// cache evict bricks already drawn in the same frame, so any budget >= one brick per channel
// renders. GL thread only.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <stop_token>
#include <unordered_map>
#include <vector>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "gpu/gl_objects.hpp"
#include "gpu/shader_library.hpp"
#include "render/brick_cache.hpp"
#include "render/brick_layout.hpp"
#include "render/frame_setup.hpp"
#include "render/image_passes.hpp"
#include "render/label_bricks.hpp"
#include "render/layer_cache.hpp"
#include "render/occupancy_grid.hpp"

namespace fluocast::render {

struct BrickRendererOptions {
  std::size_t budget_bytes = 0;  // GPU bytes for bricks (0 = unlimited)
  int forced_core = 0;           // > 0: brick every volume with this core edge (tests, benchmarks)
  std::size_t layer_cache_bytes = 128u << 20;  // float layer images kept between frames
  // Empty-space skipping inside bricks over the occupancy cells of in-memory volumes (as the
  // whole path's, same software-rasterizer rule); count_skipped_samples (tests) counts them.
  bool skip_empty_space = true;
  bool count_skipped_samples = false;
  // RenderThreadOptions' fields of these names: the cells of in-memory channels of this many
  // voxels or more come from a worker (BrickOccupancy), and the tests' hooks on it.
  std::size_t cells_on_worker_min_voxels = std::size_t{1} << 21;
  std::function<void(std::stop_token)> cell_worker_gate;
  std::function<void()> cell_worker_posted;
};

struct BrickFrameStats {
  std::uint64_t bricked_frames = 0;
  std::uint64_t bricks_drawn = 0;   // brick passes drawn
  std::uint64_t bricks_culled = 0;  // empty under the TF (or off screen): not uploaded, not drawn
  std::uint64_t label_bricks_sampled = 0;  // brick passes that sampled a label brick
  std::uint64_t label_bricks_skipped = 0;  // brick passes of the labelled channel with no label there
  std::uint64_t skipping_passes = 0;       // brick passes that step over empty cells inside their brick
  std::uint64_t samples_skipped = 0;       // samples stepped over (only with count_skipped_samples)
};

class BrickOccupancy;  // brick_occupancy.hpp

class BrickRenderer {
 public:
  static constexpr std::uint64_t kUncachedKey = ~std::uint64_t{0};
  // What the last draw did, as VolumeRenderer::DrawCounts (RenderStats counters). A MIP layer is
  // one image per channel (each resolved on its own), so its channels are cast and counted apart.
  struct LayerCounts {
    int layers_cast = 0;    // layer images ray cast in bricks
    int layers_reused = 0;  // cached layer images used instead
  };
  static core::Result<std::unique_ptr<BrickRenderer>> create(gpu::ShaderLibrary& shaders, BrickRendererOptions options);
  ~BrickRenderer();

  // Whether the bricked path can draw `frame`: every tone (layer, group and view; gamma, f(L),
  // equalization) and the SPEC §4 shading and shadow overlays are drawn as by the whole path;
  // selection tints only when `bricked_masks` (the frame's masks are host masks drawn in bricks),
  // labels only when `bricked_labels` (host IDs, BrickLabels) and not under a MIP colormap; other
  // frames use the whole-volume path, which refuses volumes over the texture limit with a clear error.
  static bool supports(const FrameSetup& frame, bool bricked_masks = false, bool bricked_labels = false);
  // Whether `timepoint` must (or, with forced_core, should) be drawn bricked. Streamed channels
  // (core::Volume::is_streamed, larger than the host budget) always are.
  bool wants(const core::Timepoint& timepoint) const;
  // Draws `frame` of `timepoint`; the RGBA8 result is in output_framebuffer(), bottom row first.
  // `masks` (by timepoint channel, null = none): the selection masks (u8, the channel's dims) the
  // frame's mask slots tint with; their bricks use the channel's layout and the same cache, and
  // bricks of a mask that hold no selected voxel are neither uploaded nor sampled.
  // `labels`: the IDs of the frame's labelled channel (FrameSetup::label_block), drawn like the
  // whole-volume LABELS variant; their bricks use the channel's layout and the same cache, and
  // bricks without a label are neither uploaded nor sampled. IDs of another size are not drawn.
  // `key` and `view` (0..3, a view of a tiled frame) identify the cached layer images as in
  // VolumeRenderer::draw: a layer whose signature, overlays and timepoint are those of its cached
  // image is not re-cast (2D-only changes rerun only the resolve and finish passes). kUncachedKey
  // never reuses an image.
  core::Status draw(const FrameSetup& frame, const std::shared_ptr<const core::Timepoint>& timepoint,
                    const std::vector<std::shared_ptr<const core::Volume>>& masks = {},
                    const BrickLabels& labels = {}, std::uint64_t key = kUncachedKey, int view = 0);
  const LayerCounts& last_counts() const { return counts_; }
  void forget(std::uint64_t key);  // every view's cached layers
  std::size_t layer_cache_bytes() const { return layers_.bytes(); }
  GLuint output_framebuffer() const { return output_framebuffer_; }
  // After drawing `frame` of `drawn`: has the brick loader read ahead the streamed bricks the
  // next frame likely needs: those of `next` (a playing series' next timepoint) this view shows,
  // else, `around`, bricks just off screen while the host budget has room. No-op without streamed
  // channels or a loader.
  void prefetch(const FrameSetup& frame, const std::shared_ptr<const core::Timepoint>& drawn,
                const std::shared_ptr<const core::Timepoint>& next, bool around);
  void read_last_float_red(std::vector<float>& out);
  // The last frame's view image after the view tone `view_tone` (1/gamma, f(L), equalization),
  // before the background and overlays, as premultiplied RGBA floats, rows bottom-up: what
  // VolumeRenderer::read_last_view_image gives for the whole volume (ComputeContext::render_view_image).
  core::Status read_last_view_image(glm::vec3 view_tone, std::vector<float>& out);

  BrickCacheStats cache_stats() const { return cache_.stats(); }
  // The bricks' share of the GPU budget (the render thread splits it with whole textures).
  void set_budget(std::size_t bytes) { cache_.set_budget(bytes); }
  // Host bytes for streamed channels' bricks (read box by box through their source).
  void set_host_budget(std::size_t bytes) { cache_.set_host_budget(bytes); }
  // Loader threads for streamed bricks (0 = read on the render thread when first drawn).
  void set_loader_threads(int threads) { cache_.set_loader_threads(threads); }
  void trim_bricks(std::size_t limit) { cache_.trim(limit); }
  std::size_t brick_bytes() const { return cache_.stats().bytes; }
  const BrickFrameStats& frame_stats() const { return frame_stats_; }
  OccupancyCounts occupancy_counts() const;  // in-brick skipping grids, since creation
  int max_texture_size() const { return max_texture_size_; }

 private:
  BrickRenderer(gpu::ShaderLibrary& shaders, BrickRendererOptions options);
  struct Targets {
    int width = 0;
    int height = 0;
    gpu::Texture view_f32;
    gpu::Framebuffer view_fb;
    gpu::Texture scratch_f32;
    gpu::Texture scratch_depth;  // MIP of a labelled channel: the largest t wins the depth test
    gpu::Framebuffer scratch_fb;
    gpu::Texture color_u8;
    gpu::Framebuffer output_fb;
    gpu::Texture group_f32;  // a group's image (groups with a tone or several layers; first use)
    gpu::Framebuffer group_fb;
    std::unique_ptr<FloatTarget> layer;  // a MIP layer's whole image (its tone needs it; first use)
    ImagePasses::Pyramid pyramid;        // equalization (first use)
    std::array<FloatTarget, ImagePasses::kShadowLevel> aux_pyramid;  // shadow blur (first use)
  };
  core::Status group_target_of(Targets& t);
  // Layout and per-brick value ranges of one channel volume (computed once per volume).
  struct VolumeBricks {
    std::weak_ptr<const core::Volume> owner;
    BrickLayout layout;
    std::vector<float> ranges;
    std::uint64_t last_use = 0;
  };
  core::Result<Targets*> targets_for(int width, int height);
  // The ray-cast variant; one_channel and tf_bits (frame_setup.hpp's TF specializations) as the
  // whole path's passes take them, for the pass's block channels.
  core::Result<const gpu::ShaderProgram*> program(bool mip, bool gradients, bool raw, bool overlays = false,
                                                  bool labels = false, bool aux = false, bool one_channel = false,
                                                  unsigned tf_bits = 0, bool skip_empty = false);
  // Ranges of a streamed volume start unknown and are filled in as its bricks are read.
  VolumeBricks& bricks_of(const std::shared_ptr<const core::Volume>& volume);
  // Per-brick value ranges of a selection mask under its channel's layout (computed once per mask).
  const std::vector<float>& mask_ranges(const std::shared_ptr<const core::Volume>& mask, const BrickLayout& layout);
  // Per brick: whether the label IDs hold a label there under `layout` (computed once per ID set).
  const std::vector<std::uint8_t>& label_occupancy(const std::shared_ptr<const HostLabelIds>& ids,
                                                   const BrickLayout& layout);
  // Draws the bricks of block channels [first, first + count) into the bound framebuffer;
  // `overlays`: with the frame's selection masks and labels (not the overlay pass).
  // read_destination: a DVR pass whose shader reads the bound image (a texture barrier between bricks).
  core::Status draw_bricks(const gpu::ShaderProgram& rp, const FrameSetup& f, const core::Timepoint& tp, int first,
                           int count, bool cull, bool overlays, bool read_destination = false);
  void set_cast_uniforms(const gpu::ShaderProgram& rp, const FrameSetup& f);
  bool screen_rect(const FrameSetup& f, const Brick& b, glm::ivec4& rect) const;

  gpu::ShaderLibrary& shaders_;
  BrickRendererOptions options_;
  BrickCache cache_;
  int max_texture_size_ = 0;
  std::unordered_map<unsigned, const gpu::ShaderProgram*> programs_;  // by variant bits
  const gpu::ShaderProgram* resolve_ = nullptr;
  ImagePasses passes_;  // the whole path's 2D passes: compose (tones), finish (view tone, overlays), pyramids
  gpu::VertexArray empty_vao_;
  gpu::Buffer channel_ubo_;
  gpu::Sampler sampler_;
  std::list<Targets> targets_;
  Targets* last_targets_ = nullptr;
  GLuint output_framebuffer_ = 0;
  std::unordered_map<const core::Volume*, VolumeBricks> volumes_;
  std::uint64_t clock_ = 0;
  std::vector<int> order_;  // visibility order, storage reused per frame
  std::vector<const gpu::ShaderProgram*> configured_;  // variants whose uniforms this frame set
  std::vector<std::uint8_t> on_screen_;  // prefetch(): per brick, storage reused
  std::array<VolumeBricks*, kMaxChannels> block_bricks_{};
  std::array<std::shared_ptr<const core::Volume>, kMaxChannels> block_volumes_{};
  std::array<std::shared_ptr<const core::Volume>, kMaxMasks> slot_masks_{};  // this frame's mask per slot
  std::array<const std::vector<float>*, kMaxMasks> slot_ranges_{};
  struct MaskBricks {
    std::weak_ptr<const core::Volume> owner;
    int core_size = 0;
    std::vector<float> ranges;
    std::uint64_t last_use = 0;
  };
  std::unordered_map<const core::Volume*, MaskBricks> masks_;
  struct LabelBrickSet {
    std::weak_ptr<const HostLabelIds> owner;
    int core_size = 0;
    std::vector<std::uint8_t> occupied;
    std::uint64_t last_use = 0;
  };
  std::unordered_map<const void*, LabelBrickSet> label_sets_;
  std::shared_ptr<const HostLabelIds> frame_labels_;  // this frame's IDs (null: none drawn)
  const std::vector<std::uint8_t>* frame_label_occupied_ = nullptr;
  BrickFrameStats frame_stats_;
  LayerCache layers_;
  LayerCounts counts_;
  std::uint64_t frame_number_ = 0;
  GLuint last_view_image_ = 0;  // the last frame's view image (a target's or a cached layer's)
  std::uint64_t last_key_ = kUncachedKey;
  std::unique_ptr<BrickOccupancy> occupancy_;  // in-brick empty-space skipping (cells, GL grid, counter)
  std::shared_ptr<const BrickCells> uploaded_cells_;  // a streamed brick's, uploaded now (refines its channel's cells)
};

}  // namespace fluocast::render
