#pragma once
// The one thread that owns the EGL context and every GL object (STYLE.md "Threads and lifetimes").
// Other modules hand it plain-data jobs and get plain-data images back; no GL type leaves render/.
//
// Contract (relied on by session/ and app/):
// - start() creates the thread, the EGL display/context (NVIDIA device platform when present,
//   else Mesa surfaceless) and returns once the context is current, or an error.
// - submit(key, job): per key at most one job is pending; a newer job for the same key replaces
//   the pending one (whose on_done is then never called). Keys are served round-robin, so one
//   busy session cannot starve another.
// - on_done runs on the render thread: it must only hand the image off (post to a strand, push
//   to an encoder queue), never block.
// - A job whose timepoint and derived frame set-up equal the previous frame of the same key is
//   answered with a copy of that frame (new scene_revision, no GPU work; RenderStats::frames_reused).
// - The destructor stops the thread, destroys GL objects in order and terminates EGL. Pending and
//   in-flight jobs are dropped without calling their on_done.
// - A job submitted while `max_pending_keys` other keys are already pending is refused: its
//   on_done gets kResourceExhausted at once, on the caller's thread (the one exception to the
//   render-thread rule; the queue stays bounded).
// - submit_compute(key, job): compute work (render/compute.hpp) run in slices between frames;
//   a key's jobs run in order, keys take turns. At most `max_compute_jobs_per_key` queued per
//   key (and `max_pending_keys` keys); beyond that on_done gets kResourceExhausted at once on the
//   caller's thread. cancel_compute(key) and forget(key) drop the key's queued and running jobs
//   (on_done gets kCancelled on the render thread); forget also destroys the key's GPU resources.
//   cancel_compute_job(key, id) drops only the job submitted with that id (others keep running).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <stop_token>
#include <string_view>
#include <vector>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/scene.hpp"

namespace fluocast::render {

struct GpuInfo {
  std::string platform;  // "device" (EGL_EXT_platform_device) or "surfaceless"
  std::string vendor;
  std::string renderer;
  std::string version;
};

// A finished frame. Pixels are RGBA8; rows are bottom-up when `bottom_up` (GL's readback order).
// Buffers come from a pool inside render/: releasing the shared_ptr returns the buffer.
struct RenderedImage {
  int width = 0;
  int height = 0;
  bool bottom_up = true;
  std::vector<std::uint8_t> rgba;
  double render_ms = 0.0;  // GPU work from job start to readback complete
  std::uint64_t scene_revision = 0;
  // Jobs with raw_max_channel >= 0 only: per pixel (same row order) the maximum stored value of
  // that channel along the ray, normalized like Volume::normalized (u8/255, u16/65535, f32 raw),
  // with no transfer function or tone mapping. Empty otherwise.
  std::vector<float> raw;
  int level = 0;  // pyramid level drawn: 0 = full resolution (always for stills)
};

struct RenderJob {
  std::shared_ptr<const core::Timepoint> timepoint;  // channel volumes, shared and immutable
  core::Scene scene;                                 // snapshot of the scene to draw
  int width = 0;
  int height = 0;
  // >= 0: also produce RenderedImage::raw, the raw maximum projection of this channel (batch
  // figures, `fluocast render --raw`); the RGBA image is then that projection in grey.
  int raw_max_channel = -1;
  // Interactive tier: may draw a coarser pyramid level (RenderedImage::level says which).
  bool interactive = false;
  // Draw the selection tints and label overlays of this key instead of the submit key's own
  // (stills, movies and independent views show their session's overlays); 0 = the submit key.
  std::uint64_t overlay_key = 0;
  // A playing series' next timepoint when it is already cached: after this frame, the brick
  // loader reads ahead the bricks of its streamed channels this view shows (issue #9 p3).
  std::shared_ptr<const core::Timepoint> prefetch_timepoint;
  std::function<void(core::Result<std::shared_ptr<const RenderedImage>>)> on_done;
};

class ComputeContext;  // render/compute.hpp (GL types; render-thread code only)

// Called repeatedly on the render thread until it returns true (finished) or an error.
using ComputeSlice = std::function<core::Result<bool>(ComputeContext&)>;

struct ComputeJob {
  std::uint64_t id = 0;  // for cancel_compute_job; 0 = cancelled only with the whole key
  ComputeSlice slice;
  // Called once on the render thread: ok after the slice reported true, the slice's error, or
  // kCancelled (cancel_compute / forget). Not called for jobs dropped at shutdown. Hand off only.
  std::function<void(core::Status)> on_done;
};

struct RenderThreadOptions {
  std::string shader_dir;      // dev override: load shaders from here instead of the embedded table
  std::size_t gpu_budget_mb = 0;  // 0 = no explicit budget
  std::size_t max_pending_keys = 1024;  // bound of the pending map (one job per key)
  std::size_t max_compute_jobs_per_key = 64;
  bool debug_context = false;  // KHR_debug context; GL debug messages go to `log`
  std::string egl_platform;    // "" automatic, "device" or "surfaceless"
  // Tests: read the float image back after every volume pass and count non-finite values
  // (RenderStats::nonfinite_values). Synchronous and slow; never in production.
  bool check_float_image = false;
  // Empty-space skipping over per-brick min/max (exact: the image does not change). Off only to
  // measure it. count_skipped_samples (tests) counts skipped samples with a shader atomic.
  bool skip_empty_space = true;
  bool count_skipped_samples = false;
  // In-memory bricked channels of at least this many voxels get their occupancy cells (a pass
  // over every voxel: seconds at 2 GiB) on a worker thread, not the render thread: their first
  // frames skip only whole bricks (same image) and later ones pick the cells up. Smaller ones
  // take milliseconds and are computed on their first pass.
  std::size_t cells_on_worker_min_voxels = std::size_t{1} << 21;
  // Tests: `cell_worker_gate` runs on that worker before each computation (it may block until its
  // stop_token is requested, at shutdown); `cell_worker_posted` after its cells are handed back.
  std::function<void(std::stop_token)> cell_worker_gate;
  std::function<void()> cell_worker_posted;
  // Float layer images kept between frames (2D-only changes and unchanged layers are not re-cast).
  // At most this much plus one frame's layers; 0 keeps only the latest frame's.
  std::size_t layer_cache_mb = 256;
  // Bricking (issue #9): volumes over GL_MAX_3D_TEXTURE_SIZE or over gpu_budget_mb are drawn as
  // bricks kept in a GPU LRU under the budget. > 0 forces bricks of this core edge for every
  // volume (tests on llvmpipe use small volumes split into many bricks).
  int brick_size = 0;
  // Multiresolution (issue #9): a 2x pyramid per timepoint (the file's levels, else built in the
  // background); interactive jobs draw the level matching the pixel footprint.
  bool multiresolution = true;
  // Only volumes of at least this many voxels get a pyramid (small ones render fast anyway, and
  // a build in progress briefly holds its timepoint).
  std::size_t multiresolution_min_voxels = std::size_t{1} << 21;
  // Streamed channels (issue #9 p3: larger than the host budget, core::Volume::is_streamed) are
  // always drawn in bricks; their voxels are read box by box into a host LRU of at most this many
  // bytes (at least one brick per drawn channel is kept while it uploads).
  std::size_t host_brick_cache_mb = 256;
  // Threads reading streamed bricks off the render thread, nearest first, ahead of their draw
  // (render/brick_loader.hpp); 0 reads each on the render thread when it is first drawn.
  int brick_loader_threads = 2;
  // After a frame, read the bricks just off screen when the host budget has room for them. Off by
  // default: measured on a zoomed, panned view it read 2-3x the bricks for no fewer waits (the
  // in-pass read-ahead already hides the few bricks a pan brings in).
  bool prefetch_around = false;
  // Where the render thread writes its few log lines (GL vendor/renderer once, GL debug messages);
  // empty = stderr. Called on the render thread.
  std::function<void(std::string_view)> log;
};

// Counters for tests and /metrics; monotonic over the thread's life.
struct RenderStats {
  std::uint64_t frames = 0;            // jobs that produced an image
  std::uint64_t failed = 0;            // jobs answered with an error
  std::uint64_t replaced = 0;          // pending jobs superseded by a newer one of the same key
  std::uint64_t texture_uploads = 0;   // channel volumes uploaded to 3D textures
  std::uint64_t texture_evictions = 0; // cached timepoints dropped from GPU memory
  std::uint64_t channels_skipped = 0;  // hidden or fully transparent channels not ray cast
  std::uint64_t frames_reused = 0;     // jobs identical to their key's previous frame: no GPU work
  std::uint64_t samples_skipped = 0;   // ray samples in empty bricks (only with count_skipped_samples)
  std::uint64_t brick_passes_skipping = 0;  // brick passes that stepped over empty cells inside their brick
  // Occupancy grids of skipping passes (whole and bricked paths): derived from the min/max cells
  // under the transfer functions, or kept because nothing they depend on changed (camera moves).
  std::uint64_t occupancy_builds = 0;
  std::uint64_t occupancy_reuses = 0;
  std::uint64_t gl_errors = 0;         // frames after which glGetError reported something
  std::uint64_t nonfinite_values = 0;  // NaN/Inf in float images (only with check_float_image)
  std::size_t texture_bytes = 0;       // GPU bytes held by cached volume textures now
  std::uint64_t compute_slices = 0;    // compute slice calls
  std::uint64_t compute_jobs_done = 0; // compute jobs that finished (ok or with an error)
  std::uint64_t compute_jobs_cancelled = 0;
  std::uint64_t layers_cast = 0;       // ray-cast passes (layers and overlay passes)
  std::uint64_t layers_reused = 0;     // layer images taken from the cache instead of re-cast
  std::uint64_t frames_2d_only = 0;    // frames that ran only 2D passes (every layer reused)
  std::size_t layer_cache_bytes = 0;   // GPU bytes held by cached layer images now
  // Bricked rendering (render/brick_renderer.hpp).
  std::uint64_t bricked_frames = 0;     // frames drawn brick by brick
  std::uint64_t bricks_drawn = 0;       // brick passes
  std::uint64_t bricks_culled = 0;      // bricks empty under the TF or off screen: neither uploaded nor drawn
  std::uint64_t brick_uploads = 0;      // bricks uploaded to the GPU
  std::uint64_t brick_evictions = 0;    // bricks dropped by the LRU (budget) or with their volume
  std::uint64_t brick_upload_bytes = 0; // bytes uploaded as bricks, total
  std::uint64_t brick_over_budget = 0;  // uploads that had to exceed the budget (one brick's channels > budget)
  std::uint64_t brick_texture_reuses = 0;  // uploads into an evicted brick's texture (no new texture allocated)
  std::size_t brick_bytes = 0;          // GPU bytes held by bricks now
  std::size_t brick_peak_bytes = 0;     // most GPU bytes ever held by bricks
  std::uint64_t coarse_frames = 0;      // interactive frames drawn from a coarser pyramid level
  // Streamed channels' host brick cache (bytes read from disk, held for uploads).
  std::uint64_t host_brick_reads = 0;       // boxes read through a channel's VoxelSource
  std::uint64_t host_brick_read_errors = 0; // reads that failed (the frame reports the error)
  std::size_t host_brick_bytes = 0;         // host bytes held by the cache now
  std::size_t host_brick_peak_bytes = 0;    // most host bytes it ever held (reads in flight included)
  std::uint64_t brick_loader_requests = 0;       // reads queued on the brick loader
  std::uint64_t brick_loader_prefetch_hits = 0;  // bricks read ahead and ready when drawn
  std::uint64_t brick_loader_drops = 0;          // stale requests dropped (newer frame, volume gone)
  std::uint64_t brick_loader_waits = 0;          // times the render thread waited for a read
  std::uint64_t brick_loader_wait_us = 0;        // total time it waited
};

class RenderThread {
 public:
  static core::Result<std::unique_ptr<RenderThread>> start(const RenderThreadOptions& options = {});
  virtual ~RenderThread() = default;
  RenderThread(const RenderThread&) = delete;
  RenderThread& operator=(const RenderThread&) = delete;

  virtual const GpuInfo& gpu_info() const = 0;
  virtual void submit(std::uint64_t key, RenderJob job) = 0;
  // Drops the pending job of `key`; called when a session closes.
  virtual void forget(std::uint64_t key) = 0;
  virtual RenderStats stats() const = 0;
  virtual void submit_compute(std::uint64_t key, ComputeJob job) = 0;
  virtual void cancel_compute(std::uint64_t key) = 0;
  // Cancels the key's queued or running job with this id (nothing when it already ended).
  virtual void cancel_compute_job(std::uint64_t key, std::uint64_t job_id) = 0;

 protected:
  RenderThread() = default;
};

}  // namespace fluocast::render
