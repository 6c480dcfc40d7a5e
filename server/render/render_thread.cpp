#include "render/render_thread.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <deque>
#include <cstdio>
#include <map>
#include <exception>
#include <future>
#include <mutex>
#include <optional>
#include <thread>

#include "gpu/egl_context.hpp"
#include "gpu/gl_objects.hpp"
#include "gpu/shader_library.hpp"
#include "render/compute.hpp"
#include "render/brick_renderer.hpp"
#include "render/frame_setup.hpp"
#include "render/level_pyramid.hpp"
#include "render/image_pool.hpp"
#include "render/job_queue.hpp"
#include "render/readback.hpp"
#include "render/volume_renderer.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {

namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kPooledImages = 8;
constexpr std::size_t kMaxForgotten = 4096;
constexpr std::size_t kMaxRememberedFrames = 64;
constexpr std::uint64_t kFenceWaitNs = 100'000'000;  // one wait slice
constexpr int kFenceWaitSlices = 300;                // 30 s before a frame is declared lost

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

void default_log(std::string_view line) {
  std::fprintf(stderr, "%.*s\n", static_cast<int>(line.size()), line.data());
}

void APIENTRY on_gl_debug(GLenum /*source*/, GLenum type, GLuint /*id*/, GLenum severity, GLsizei length,
                            const GLchar* message, const void* user) {
  if (severity == GL_DEBUG_SEVERITY_NOTIFICATION) return;
  const auto& log = *static_cast<const std::function<void(std::string_view)>*>(user);
  std::string line = type == GL_DEBUG_TYPE_ERROR ? "render: GL error: " : "render: GL: ";
  line.append(message, length < 0 ? std::char_traits<char>::length(message) : static_cast<std::size_t>(length));
  log(line);
}

// Everything that lives on the GL thread, declared so that destruction runs in reverse: GL
// objects first, the context (and EGL display) last.
struct GlState {
  std::unique_ptr<gpu::EglContext> context;
  std::unique_ptr<gpu::ShaderLibrary> shaders;
  std::unique_ptr<VolumeRenderer> renderer;
  std::unique_ptr<VolumeTextureCache> textures;
  std::unique_ptr<BrickRenderer> bricks;  // volumes over the texture limit or the budget (issue #9)
  std::unique_ptr<PyramidBuilder> pyramids;  // multiresolution levels, built off this thread
  std::unique_ptr<Readback> readback;
};

// Whole-volume textures and bricks share the one GPU budget (`total` bytes, 0 = none). Before a
// whole-texture use of `whole` (a frame or a compute job), bricks make room for its textures;
// before a bricked draw (`whole` null), textures are cut to half the budget (small coarse levels
// stay for the next interactive frame) and bricks get the rest.
void share_gpu_budget(GlState& gl, std::size_t total, const core::Timepoint* whole) {
  if (total == 0) return;
  if (whole != nullptr) {
    const std::size_t textures = gl.textures->bytes() + gl.textures->missing_bytes(*whole);
    gl.bricks->trim_bricks(total - std::min(total, textures));
    gl.textures->set_budget(total - std::min(total, gl.bricks->brick_bytes()));
  } else {
    gl.textures->trim(total / 2, nullptr);
    gl.bricks->set_budget(total - std::min(total, gl.textures->bytes()));
  }
}

struct InFlight {
  std::uint64_t key = 0;
  RenderJob job;
  FrameSetup frame;
  int slot = -1;
  Clock::time_point start;
  std::vector<float> raw;  // raw projection jobs only
  int level = 0;           // pyramid level drawn
  int views = 1;           // tiled frames (SPEC §3 views): frame is view 0's, extra_frames the others
  std::array<FrameSetup, core::kMaxViews - 1> extra_frames;
};

// The last frame of one key, to answer an identical job without GPU work.
struct LastFrame {
  std::weak_ptr<const core::Timepoint> timepoint;
  FrameSetup frame;
  int views = 1;
  std::array<FrameSetup, core::kMaxViews - 1> extra_frames;
  std::shared_ptr<const RenderedImage> image;
};

// A key's compute state on the render thread: queued/running jobs, resources, overlays.
struct ComputeKey {
  std::deque<ComputeJob> jobs;  // front = running
  std::map<std::string, std::unique_ptr<GpuResource>, std::less<>> resources;
  std::vector<ChannelOverlay> overlays;  // by channel
  std::uint64_t generation = 0;          // changes with every compute slice (overlays may change)
};

class GlRenderThread final : public RenderThread {
 public:
  explicit GlRenderThread(RenderThreadOptions options)
      : options_(std::move(options)), queue_(options_.max_pending_keys), pool_(ImagePool::create(kPooledImages)) {
    if (!options_.log) options_.log = default_log;
  }

  ~GlRenderThread() override {
    queue_.close();
    if (thread_.joinable()) thread_.join();
  }

  core::Status launch() {
    std::promise<core::Status> started;
    auto result = started.get_future();
    thread_ = std::thread([this, &started] { run(started); });
    core::Status status = result.get();
    if (!status) {
      queue_.close();
      thread_.join();
    }
    return status;
  }

  const GpuInfo& gpu_info() const override { return info_; }

  void submit(std::uint64_t key, RenderJob job) override {
    const auto pushed = queue_.push(key, job);
    if (pushed == JobQueue<RenderJob>::Push::kFull || pushed == JobQueue<RenderJob>::Push::kClosed) {
      {
        std::lock_guard lock(stats_mutex_);
        ++stats_.failed;
      }
      if (job.on_done) {
        job.on_done(core::make_error(core::ErrorCode::kResourceExhausted,
                                     pushed == JobQueue<RenderJob>::Push::kFull ? "too many views waiting for the renderer"
                                                                                : "the renderer is shutting down"));
      }
    }
  }

  void forget(std::uint64_t key) override {
    queue_.forget(key);
    std::lock_guard lock(forgotten_mutex_);
    if (forgotten_.size() < kMaxForgotten) forgotten_.push_back(key);
  }

  void submit_compute(std::uint64_t key, ComputeJob job) override {
    const char* refusal = nullptr;
    {
      std::lock_guard lock(compute_mutex_);
      auto count = compute_counts_.find(key);
      if (queue_.closed()) {
        refusal = "the renderer is shutting down";
      } else if (count == compute_counts_.end() && compute_counts_.size() >= options_.max_pending_keys) {
        refusal = "too many views waiting for the renderer";
      } else if (count != compute_counts_.end() && count->second >= options_.max_compute_jobs_per_key) {
        refusal = "too many jobs queued for this session";
      } else {
        ++compute_counts_[key];
        compute_inbox_.emplace_back(key, std::move(job));
      }
    }
    if (refusal != nullptr) {
      if (job.on_done) job.on_done(core::make_error(core::ErrorCode::kResourceExhausted, refusal));
      return;
    }
    queue_.wake();
  }

  void cancel_compute(std::uint64_t key) override { cancel_compute_job(key, kAllJobs); }

  void cancel_compute_job(std::uint64_t key, std::uint64_t job_id) override {
    if (job_id == 0) return;  // id 0 names no job
    {
      std::lock_guard lock(compute_mutex_);
      if (compute_cancels_.size() < kMaxForgotten) compute_cancels_.emplace_back(key, job_id);
    }
    queue_.wake();
  }

  RenderStats stats() const override {
    std::lock_guard lock(stats_mutex_);
    RenderStats s = stats_;
    s.replaced = queue_.replaced();
    return s;
  }

 private:
  void run(std::promise<core::Status>& started) {
    GlState gl;
    {
      gpu::EglOptions egl;
      egl.debug_context = options_.debug_context;
      egl.platform = options_.egl_platform;
      auto context = gpu::EglContext::create(egl);
      if (!context) {
        started.set_value(context.error());
        return;
      }
      gl.context = std::move(context.value());
    }
    if (options_.debug_context) {
      glEnable(GL_DEBUG_OUTPUT);
      glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
      glDebugMessageCallback(on_gl_debug, &options_.log);
    }
    gl.shaders = std::make_unique<gpu::ShaderLibrary>(options_.shader_dir);
    VolumeRenderer::Options renderer_options;
    renderer_options.skip_empty_space = options_.skip_empty_space;
    renderer_options.count_skipped_samples = options_.count_skipped_samples;
    renderer_options.layer_cache_bytes = options_.layer_cache_mb * 1024u * 1024u;
    auto renderer = VolumeRenderer::create(*gl.shaders, renderer_options);
    if (!renderer) {
      started.set_value(renderer.error());
      return;
    }
    gl.renderer = std::move(renderer.value());
    renderer_ = gl.renderer.get();
    gl.textures = std::make_unique<VolumeTextureCache>(options_.gpu_budget_mb * 1024u * 1024u);
    BrickRendererOptions brick_options;
    brick_options.budget_bytes = options_.gpu_budget_mb * 1024u * 1024u;
    brick_options.forced_core = options_.brick_size;
    brick_options.layer_cache_bytes = options_.layer_cache_mb * 1024u * 1024u;
    brick_options.skip_empty_space = options_.skip_empty_space;
    brick_options.count_skipped_samples = options_.count_skipped_samples;
    brick_options.cells_on_worker_min_voxels = options_.cells_on_worker_min_voxels;
    brick_options.cell_worker_gate = options_.cell_worker_gate;
    brick_options.cell_worker_posted = options_.cell_worker_posted;
    auto bricks = BrickRenderer::create(*gl.shaders, brick_options);
    if (!bricks) {
      started.set_value(bricks.error());
      return;
    }
    gl.bricks = std::move(bricks.value());
    bricks_ = gl.bricks.get();
    gl.bricks->set_host_budget(options_.host_brick_cache_mb * 1024u * 1024u);
    gl.bricks->set_loader_threads(std::clamp(options_.brick_loader_threads, 0, 2));
    // Levels built from streamed timepoints are kept within half the host brick cache and read in
    // boxes of at most a quarter of it (8 MiB at most; at least one chunk per 2x block).
    if (options_.multiresolution) {
      StreamedPyramidOptions streamed;
      streamed.kept_bytes = options_.host_brick_cache_mb * 1024u * 1024u / 2;
      streamed.box_bytes = std::min(streamed.box_bytes, options_.host_brick_cache_mb * 1024u * 1024u / 4);
      gl.pyramids = std::make_unique<PyramidBuilder>(8, streamed);
    }
    gl.readback = std::make_unique<Readback>();

    const auto& ci = gl.context->info();
    info_ = GpuInfo{ci.platform, ci.vendor, ci.renderer, ci.version};
    options_.log("render: OpenGL " + ci.version + " | " + ci.vendor + " | " + ci.renderer + " (EGL " + ci.platform +
                 ", " + ci.egl_vendor + ")");
    in_flight_.reserve(Readback::kSlots);
    started.set_value(core::Status{});
    loop(gl);
    renderer_ = nullptr;
    bricks_ = nullptr;
    // Shutdown: in-flight frames are dropped; GlState's destructor frees GL objects, then EGL.
    for (auto& f : in_flight_) gl.readback->cancel(f.slot);
    in_flight_.clear();
    last_frames_.clear();
    compute_.clear();  // jobs dropped at shutdown get no on_done; resources die with the context current
    if (options_.debug_context) glDebugMessageCallback(nullptr, nullptr);
  }

  void loop(GlState& gl) {
    while (true) {
      bool started_one = false;
      if (gl.readback->free_slot() >= 0) {
        auto next = queue_.pop(/*wait=*/in_flight_.empty() && !has_compute_work());
        if (queue_.closed()) return;
        if (next) {
          drop_forgotten_frames();
          begin(gl, next->first, std::move(next->second));
          started_one = true;
        }
      }
      // One compute slice per turn, so frames and compute take turns.
      const bool computed = run_compute_slice(gl);
      if (in_flight_.empty()) continue;
      // Complete the oldest frame: wait for it when nothing new could be started meanwhile.
      const bool must_wait = (!started_one && !computed) || gl.readback->free_slot() < 0;
      InFlight& oldest = in_flight_.front();
      bool ready = gl.readback->ready(oldest.slot, 0);
      for (int i = 0; must_wait && !ready && i < kFenceWaitSlices; ++i) ready = gl.readback->ready(oldest.slot, kFenceWaitNs);
      if (!ready && !must_wait) continue;
      InFlight done = std::move(in_flight_.front());
      in_flight_.erase(in_flight_.begin());
      if (!ready) {
        gl.readback->cancel(done.slot);
        fail(done.job, core::make_error(core::ErrorCode::kGpu, "the GPU did not finish a frame in time"));
        continue;
      }
      complete(gl, std::move(done));
    }
  }

  void fail(RenderJob& job, core::Error error) {
    {
      std::lock_guard lock(stats_mutex_);
      ++stats_.failed;
    }
    // Drop the job's references (timepoint) before anyone is told, so a caller that reacts by
    // releasing the timepoint really frees it.
    auto on_done = std::move(job.on_done);
    job = RenderJob{};
    if (on_done) on_done(std::move(error));
  }

  // Drops the remembered frames of keys forgotten since the last job (their images are pooled memory).
  void drop_forgotten_frames() {
    std::vector<std::uint64_t> keys;
    {
      std::lock_guard lock(forgotten_mutex_);
      keys.swap(forgotten_);
    }
    for (std::uint64_t key : keys) {
      last_frames_.erase(key);
      borrowed_overlays_.erase(key);
      forget_layers(key);  // its cached layer images
      cancel_compute_jobs(key);
      compute_.erase(key);  // resources are destroyed here, on the GL thread
      reserved_gpu_.erase(key);
    }
  }

  // Drops the key's cached layer images on both paths.
  void forget_layers(std::uint64_t key) {
    if (renderer_ != nullptr) renderer_->forget(key);
    if (bricks_ != nullptr) bricks_->forget(key);
  }

  bool has_compute_work() const {
    for (const auto& [key, state] : compute_) {
      if (!state.jobs.empty()) return true;
    }
    return false;
  }

  // Moves newly submitted jobs in and applies cancellations (render thread).
  void take_compute_inbox() {
    std::vector<std::pair<std::uint64_t, ComputeJob>> inbox;
    std::vector<std::pair<std::uint64_t, std::uint64_t>> cancels;
    {
      std::lock_guard lock(compute_mutex_);
      if (compute_inbox_.empty() && compute_cancels_.empty()) return;
      inbox.swap(compute_inbox_);
      cancels.swap(compute_cancels_);
    }
    for (auto& [key, job] : inbox) compute_[key].jobs.push_back(std::move(job));
    for (auto [key, job_id] : cancels) cancel_compute_jobs(key, job_id);
  }

  // Cancels the key's jobs with `job_id` (kAllJobs: every job). Runs between slices, so a running
  // job simply gets no further slice.
  void cancel_compute_jobs(std::uint64_t key, std::uint64_t job_id = kAllJobs) {
    auto it = compute_.find(key);
    if (it == compute_.end() || it->second.jobs.empty()) return;
    std::deque<ComputeJob> jobs;
    if (job_id == kAllJobs) {
      jobs.swap(it->second.jobs);
    } else {
      auto& queued = it->second.jobs;
      for (auto job = queued.begin(); job != queued.end();) {
        if (job->id == job_id) {
          jobs.push_back(std::move(*job));
          job = queued.erase(job);
        } else {
          ++job;
        }
      }
    }
    for (auto& job : jobs) {
      auto on_done = std::move(job.on_done);
      job = ComputeJob{};
      finish_compute(key, /*cancelled=*/true);
      if (on_done) on_done(core::make_error(core::ErrorCode::kCancelled, "cancelled"));
    }
  }

  void finish_compute(std::uint64_t key, bool cancelled) {
    {
      std::lock_guard lock(compute_mutex_);
      auto count = compute_counts_.find(key);
      if (count != compute_counts_.end() && --count->second == 0) compute_counts_.erase(count);
    }
    std::lock_guard lock(stats_mutex_);
    ++(cancelled ? stats_.compute_jobs_cancelled : stats_.compute_jobs_done);
  }

  class KeyContext final : public ComputeContext {
   public:
    KeyContext(GlRenderThread& owner, GlState& gl, std::uint64_t key, ComputeKey& state)
        : owner_(owner), gl_(gl), key_(key), state_(state) {}
    std::uint64_t key() const override { return key_; }
    gpu::ShaderLibrary& shaders() override { return *gl_.shaders; }
    core::Result<GLuint> channel_texture(const std::shared_ptr<const core::Timepoint>& timepoint, int channel) override {
      if (!timepoint) return core::make_error(core::ErrorCode::kInvalidArgument, "no timepoint");
      share_gpu_budget(gl_, owner_.gpu_budget_bytes(), timepoint.get());
      auto textures = gl_.textures->textures(timepoint);
      if (!textures) return textures.error();
      if (channel < 0 || static_cast<std::size_t>(channel) >= textures.value()->size()) {
        return core::make_error(core::ErrorCode::kInvalidArgument, "no such channel");
      }
      return (*textures.value())[static_cast<std::size_t>(channel)].volume.id();
    }
    bool bricked(const core::Timepoint& timepoint) const override { return gl_.bricks->wants(timepoint); }
    core::Status reserve_gpu_bytes(std::size_t bytes) override {
      const std::size_t total = owner_.options_.gpu_budget_mb * 1024u * 1024u;
      auto& reserved = owner_.reserved_gpu_;
      reserved.erase(key_);
      if (bytes == 0 || total == 0) {
        if (bytes != 0) reserved[key_] = bytes;
        return {};
      }
      std::size_t others = 0;
      for (const auto& [key, held] : reserved) others += held;
      // Reservations may take half of the budget: frames keep the other half while a job runs.
      const std::size_t grantable = total / 2 - std::min(total / 2, others);
      if (bytes > grantable) {
        constexpr double kMiB = 1024.0 * 1024.0;
        char message[200];
        std::snprintf(message, sizeof message,
                      "needs %.1f MiB of GPU memory, more than the %.1f MiB compute jobs may hold (half of the GPU budget)",
                      static_cast<double>(bytes) / kMiB, static_cast<double>(grantable) / kMiB);
        return core::make_error(core::ErrorCode::kResourceExhausted, message);
      }
      reserved[key_] = bytes;
      // Make room now: textures and bricks together keep to what the reservations leave.
      const std::size_t rest = owner_.gpu_budget_bytes();
      gl_.textures->trim(rest, nullptr);
      gl_.bricks->trim_bricks(rest - std::min(rest, gl_.textures->bytes()));
      return {};
    }
    GpuResource* resource(std::string_view name) override {
      auto it = state_.resources.find(name);
      return it == state_.resources.end() ? nullptr : it->second.get();
    }
    void put_resource(std::string_view name, std::unique_ptr<GpuResource> resource) override {
      if (!resource) {
        if (auto it = state_.resources.find(name); it != state_.resources.end()) state_.resources.erase(it);
        return;
      }
      state_.resources.insert_or_assign(std::string(name), std::move(resource));
    }
    void set_overlay(int channel, const ChannelOverlay& overlay) override {
      if (channel < 0) return;
      const auto index = static_cast<std::size_t>(channel);
      if (state_.overlays.size() <= index) state_.overlays.resize(index + 1);
      state_.overlays[index] = overlay;
    }
    ChannelOverlay overlay(int channel) const override {
      if (channel < 0 || static_cast<std::size_t>(channel) >= state_.overlays.size()) return {};
      return state_.overlays[static_cast<std::size_t>(channel)];
    }
    core::Status render_view_image(const std::shared_ptr<const core::Timepoint>& timepoint, const core::Scene& scene,
                                   int width, int height, std::vector<float>& rgba) override {
      rgba.clear();
      if (!timepoint) return core::make_error(core::ErrorCode::kInvalidArgument, "no timepoint");
      auto frame = make_frame_setup(timepoint.get(), scene, width, height);
      if (!frame) return frame.error();
      if (gl_.bricks->wants(*timepoint)) {
        // A volume drawn in bricks (issue #9): the same frame through the bricked path, within
        // the budget, never as whole textures.
        if (!BrickRenderer::supports(frame.value())) {
          return core::make_error(core::ErrorCode::kUnsupported,
                                  "this view (selections or labels over it) is not drawn on volumes drawn in bricks");
        }
        share_gpu_budget(gl_, owner_.gpu_budget_bytes(), nullptr);
        if (auto drawn = gl_.bricks->draw(frame.value(), timepoint); !drawn) return drawn;
        return gl_.bricks->read_last_view_image(frame->view_tone, rgba);
      }
      share_gpu_budget(gl_, owner_.gpu_budget_bytes(), timepoint.get());
      auto textures = gl_.textures->textures(timepoint);
      if (!textures) return textures.error();
      // Uncached: these one-off images must not replace the layer images of the key's frames.
      if (auto drawn = gl_.renderer->draw(frame.value(), *textures.value()); !drawn) return drawn;
      return gl_.renderer->read_last_view_image(rgba);
    }

   private:
    GlRenderThread& owner_;
    GlState& gl_;
    std::uint64_t key_;
    ComputeKey& state_;
  };

  // Runs one slice of the next key's front job (round-robin over keys); false when idle.
  bool run_compute_slice(GlState& gl) {
    drop_forgotten_frames();
    take_compute_inbox();
    if (!has_compute_work()) return false;
    auto it = compute_.upper_bound(last_compute_key_);
    for (std::size_t tries = 0; tries <= compute_.size(); ++tries) {
      if (it == compute_.end()) it = compute_.begin();
      if (!it->second.jobs.empty()) break;
      ++it;
    }
    const std::uint64_t key = it->first;
    ComputeKey& state = it->second;
    last_compute_key_ = key;
    state.generation = ++compute_generations_;  // keys borrowing these overlays drop their caches
    last_frames_.erase(key);  // the slice may change what this key's frames show
    forget_layers(key);  // ... and its cached layer images
    KeyContext context(*this, gl, key, state);
    core::Result<bool> outcome = false;
    try {
      outcome = state.jobs.front().slice(context);
    } catch (const std::exception& e) {
      outcome = core::make_error(core::ErrorCode::kInternal, std::string("compute failed: ") + e.what());
    }
    if (gpu::take_gl_error() != GL_NO_ERROR) note_gl_error();
    {
      std::lock_guard lock(stats_mutex_);
      ++stats_.compute_slices;
      stats_.texture_uploads = gl.textures->uploads();
      stats_.texture_bytes = gl.textures->bytes();
      note_brick_stats(gl);
    }
    if (outcome && !outcome.value()) return true;
    // Finished or failed: destroy the job (its captures) before telling anyone.
    auto on_done = std::move(state.jobs.front().on_done);
    state.jobs.pop_front();
    finish_compute(key, /*cancelled=*/false);
    if (on_done) on_done(outcome ? core::Status{} : core::Status{outcome.error()});
    return true;
  }

  // Answers `job` with a copy of its key's previous frame when nothing it depends on changed.
  // `frames` holds one FrameSetup per view (tiled frames) or just `views` = 1.
  bool reuse_last_frame(std::uint64_t key, RenderJob& job, const FrameSetup* frames, int views, Clock::time_point start) {
    auto it = last_frames_.find(key);
    if (it == last_frames_.end()) return false;
    const LastFrame& last = it->second;
    const bool same_timepoint = !last.timepoint.expired() && last.timepoint.lock() == job.timepoint;
    if (!same_timepoint || last.views != views || !(last.frame == frames[0])) return false;
    for (int v = 1; v < views; ++v) {
      if (!(last.extra_frames[static_cast<std::size_t>(v - 1)] == frames[v])) return false;
    }
    auto image = pool_->acquire(last.image->width, last.image->height);
    image->rgba = last.image->rgba;  // same size: no reallocation
    image->bottom_up = last.image->bottom_up;
    image->scene_revision = job.scene.revision;
    image->render_ms = ms_since(start);
    image->raw = last.image->raw;
    image->level = last.image->level;
    {
      std::lock_guard lock(stats_mutex_);
      ++stats_.frames;
      ++stats_.frames_reused;
    }
    auto on_done = std::move(job.on_done);
    job = RenderJob{};
    on_done(std::shared_ptr<const RenderedImage>(std::move(image)));
    return true;
  }

  // The key's overlays for this frame (overlay_textures_, by channel): selection masks first
  // (SPEC §6 tint, apply_overlays), then at most one labelled channel (issue #8). No overlay
  // leaves the frame (and its shader variant) as it was.
  void apply_key_overlays(std::uint64_t key, FrameSetup& frame) {
    overlay_textures_.clear();  // capacity is kept: no allocation in steady state
    for (auto& m : brick_masks_) m.reset();
    brick_labels_ = BrickLabels{};
    gl_masks_ = bricked_masks_ = false;
    auto it = compute_.find(key);
    if (it == compute_.end()) return;
    const auto& overlays = it->second.overlays;
    has_mask_.assign(overlays.size(), false);
    bool any_mask = false;
    for (std::size_t c = 0; c < overlays.size(); ++c) {
      if (overlays[c].selection_bricks) {
        has_mask_[c] = any_mask = bricked_masks_ = true;
        if (brick_masks_.size() < overlays.size()) brick_masks_.resize(overlays.size());
        brick_masks_[c] = overlays[c].selection_bricks;
        continue;
      }
      if (overlays[c].selection_mask == 0) continue;
      has_mask_[c] = any_mask = gl_masks_ = true;
      overlay_textures_.resize(overlays.size());
      overlay_textures_[c].selection_mask = overlays[c].selection_mask;
    }
    if (any_mask) apply_overlays(frame, has_mask_, 0);
    for (std::size_t c = 0; c < overlays.size(); ++c) {
      const ChannelOverlay& o = overlays[c];
      if (o.label_bricks && o.label_colors != 0) {  // host IDs of a bricked channel (issue #9)
        brick_labels_ = BrickLabels{o.label_bricks, o.label_colors};
        const auto revision = static_cast<std::uint64_t>(reinterpret_cast<std::uintptr_t>(o.label_bricks.get())) ^ o.label_colors;
        apply_label_overlay(frame, static_cast<int>(c), o.highlighted_label, o.label_mip_shaded, revision);
        return;
      }
      if (o.labels == 0 || o.label_colors == 0) continue;
      overlay_textures_.resize(overlays.size());
      overlay_textures_[c].labels = o.labels;
      overlay_textures_[c].label_colors = o.label_colors;
      apply_label_overlay(frame, static_cast<int>(c), o.highlighted_label, o.label_mip_shaded, o.labels);
      return;  // one labelled channel per frame (the ray caster binds one label volume)
    }
  }

  // The key whose overlays `job` shows. A key borrowing another's overlays (RenderJob::overlay_key)
  // is not told when they change (compute slices run on the other key), so its remembered frame
  // and cached layers go whenever the lender has run a slice since this key last drew.
  std::uint64_t overlay_source(std::uint64_t key, const RenderJob& job) {
    if (job.overlay_key == 0 || job.overlay_key == key) return key;
    auto lender = compute_.find(job.overlay_key);
    const std::uint64_t generation = lender == compute_.end() ? 0 : lender->second.generation;
    auto it = borrowed_overlays_.find(key);
    if (it == borrowed_overlays_.end() || it->second.lender != job.overlay_key || it->second.generation != generation) {
      last_frames_.erase(key);
      forget_layers(key);
      // Bounded: an entry dropped here only costs that key one re-cast.
      if (it == borrowed_overlays_.end() && borrowed_overlays_.size() >= kMaxRememberedFrames) {
        borrowed_overlays_.erase(borrowed_overlays_.begin());
      }
      borrowed_overlays_[key] = BorrowedOverlays{job.overlay_key, generation};
    }
    return job.overlay_key;
  }

  void begin(GlState& gl, std::uint64_t key, RenderJob job) {
    if (!job.on_done) return;  // nobody waits for it
    const auto start = Clock::now();
    try {
      if (job.scene.layout != core::ViewLayout::kSingle) return begin_tiled(gl, key, std::move(job), start);
      auto frame = make_frame_setup(job.timepoint.get(), job.scene, job.width, job.height, job.raw_max_channel);
      if (!frame) return fail(job, frame.error());
      // Multiresolution: the interactive tier draws the pyramid level matching the pixel footprint.
      // Only a coarse level is held here, never a second reference to the job's timepoint: reuse and
      // failure release the job before telling the caller, who may then expect the timepoint freed.
      std::shared_ptr<const core::Timepoint> coarse;
      const std::uint64_t overlays_of = overlay_source(key, job);
      // A selection held in bricks is full resolution: a coarse level draws a box-averaged copy of
      // it (coarse_selection), or the frame falls back to level 0 when none fits the level's grid.
      std::optional<FrameSetup> full_frame;
      // Labels held in bricks are full resolution too: their frames draw level 0.
      if (has_bricked_selection(overlays_of)) full_frame = frame.value();
      int level = choose_level(gl, job, frame.value(), coarse);
      apply_key_overlays(overlays_of, frame.value());
      if (coarse && ((bricked_masks_ && !coarse_selection(gl, *coarse, frame.value())) || brick_labels_.ids)) {
        frame.value() = std::move(*full_frame);
        coarse.reset();
        level = 0;
        apply_key_overlays(overlays_of, frame.value());
      }
      if (in_flight_.empty() && reuse_last_frame(key, job, &frame.value(), 1, start)) return;
      const std::shared_ptr<const core::Timepoint>& shown = coarse ? coarse : job.timepoint;
      if (gl.bricks->wants(*shown) &&
          BrickRenderer::supports(frame.value(), bricked_masks_ && !gl_masks_, brick_labels_.ids != nullptr)) {
        return begin_bricked(gl, key, std::move(job), std::move(frame.value()), start, std::move(coarse), level);
      }
      share_gpu_budget(gl, gpu_budget_bytes(), shown.get());
      auto textures = gl.textures->textures(shown);
      if (!textures) return fail(job, textures.error());
      gl.textures->evict(shown.get());
      if (auto drawn = gl.renderer->draw(key, shown, frame.value(), *textures.value(), overlay_textures_); !drawn) {
        note_gl_error();
        return fail(job, drawn.error());
      }
      if (options_.count_skipped_samples) {
        const std::uint64_t skipped = gl.renderer->last_skipped_samples();
        std::lock_guard lock(stats_mutex_);
        stats_.samples_skipped += skipped;
      }
      if (options_.check_float_image) {
        const std::size_t bad = gl.renderer->count_nonfinite_in_last_float_image();
        std::lock_guard lock(stats_mutex_);
        stats_.nonfinite_values += bad;
      }
      std::vector<float> raw;
      if (frame->raw_channel >= 0) gl.renderer->read_last_float_red(raw);  // batch path: synchronous
      const int slot = gl.readback->free_slot();
      if (auto s = gl.readback->start(slot, gl.renderer->output_framebuffer(), job.width, job.height); !s) {
        note_gl_error();
        return fail(job, s.error());
      }
      note_frame_stats(gl, frame->skipped_channels);
      in_flight_.push_back(InFlight{key, std::move(job), std::move(frame.value()), slot, start, std::move(raw), level});
    } catch (const std::exception& e) {
      fail(job, core::make_error(core::ErrorCode::kResourceExhausted, std::string("rendering failed: ") + e.what()));
    }
  }

  // The bricked path (render/brick_renderer.hpp): same frame set-up, bricks instead of whole textures.
  // `coarse`: the pyramid level drawn, null for the job's own timepoint (full resolution).
  void begin_bricked(GlState& gl, std::uint64_t key, RenderJob job, FrameSetup frame, Clock::time_point start,
                     std::shared_ptr<const core::Timepoint> coarse, int level) {
    share_gpu_budget(gl, gpu_budget_bytes(), nullptr);
    if (auto drawn = gl.bricks->draw(frame, coarse ? coarse : job.timepoint, brick_masks_, brick_labels_, key); !drawn) {
      note_bricked_failure(gl, drawn.error());
      return fail(job, drawn.error());
    }
    std::vector<float> raw;
    if (frame.raw_channel >= 0) gl.bricks->read_last_float_red(raw);
    const int slot = gl.readback->free_slot();
    if (auto s = gl.readback->start(slot, gl.bricks->output_framebuffer(), job.width, job.height); !s) {
      note_gl_error();
      return fail(job, s.error());
    }
    // Streamed channels: read ahead what the next frame will likely draw (the loader works while
    // this frame is read back and encoded).
    gl.bricks->prefetch(frame, coarse ? coarse : job.timepoint, job.prefetch_timepoint, options_.prefetch_around);
    job.prefetch_timepoint.reset();
    {
      std::lock_guard lock(stats_mutex_);
      stats_.channels_skipped += static_cast<std::uint64_t>(frame.skipped_channels);
      note_layer_counts(gl.bricks->last_counts().layers_cast, gl.bricks->last_counts().layers_reused);
      stats_.layer_cache_bytes = gl.renderer->layer_cache_bytes() + gl.bricks->layer_cache_bytes();
      note_brick_stats(gl);
      stats_.texture_evictions = gl.textures->evictions();
      stats_.texture_bytes = gl.textures->bytes();
    }
    in_flight_.push_back(InFlight{key, std::move(job), std::move(frame), slot, start, std::move(raw), level});
  }

  // Requests the pyramid of every timepoint shown (built in the background, or the file's levels)
  // and, for interactive jobs once it is ready, switches `frame` to the level whose voxels
  // match the pixel footprint, setting `coarse` to that level. Returns the level drawn (0 = full
  // resolution, `coarse` left null).
  int choose_level(GlState& gl, const RenderJob& job, FrameSetup& frame, std::shared_ptr<const core::Timepoint>& coarse) {
    if (!gl.pyramids || job.raw_max_channel >= 0 || job.timepoint->channels.empty()) return 0;
    if (job.timepoint->channels.front()->voxel_count() < options_.multiresolution_min_voxels) return 0;
    auto pyramid = gl.pyramids->find_or_request(job.timepoint);
    if (!pyramid || !job.interactive) return 0;
    const int level = level_for_footprint(*pyramid, job.scene.view.camera, job.height);
    if (level <= 0) return 0;
    const auto& coarse_tp = pyramid->levels[static_cast<std::size_t>(level)];
    auto coarse_frame = make_level_frame_setup(frame, *coarse_tp, job.scene, job.width, job.height);
    if (!coarse_frame) return 0;
    frame = std::move(coarse_frame.value());
    coarse = coarse_tp;
    {
      std::lock_guard lock(stats_mutex_);
      ++stats_.coarse_frames;
    }
    return level;
  }

  // The budget frames and cached textures may use: the GPU budget less the compute jobs'
  // reservations (ComputeContext::reserve_gpu_bytes); 0 = no budget.
  // Coarse copies of bricked selections for pyramid levels, made on first use with the levels'
  // own box average (the same factor chain, so the grids match) and kept while the mask lives.
  struct CoarseMask {
    std::weak_ptr<const core::Volume> base;
    glm::ivec3 dims{0};
    std::shared_ptr<const core::Volume> mask;
    gpu::Texture texture;  // for the whole-volume path, uploaded on first use
    std::uint64_t last_use = 0;
  };
  static constexpr std::size_t kMaxCoarseMasks = 8;

  CoarseMask* coarse_mask(const std::shared_ptr<const core::Volume>& base, glm::ivec3 dims) {
    std::erase_if(coarse_masks_, [](const CoarseMask& m) { return m.base.expired(); });
    for (auto& m : coarse_masks_) {
      if (m.dims == dims && m.base.lock() == base) {
        m.last_use = ++coarse_clock_;
        return &m;
      }
    }
    std::shared_ptr<const core::Volume> level = base;
    while (level->dims() != dims) {
      const glm::ivec3 f = pyramid_factors(level->spacing_um(), level->dims());
      if (f == glm::ivec3(1)) return nullptr;
      level = downsample(*level, f);
      if (!level) return nullptr;  // a streamed (sparse) selection has no coarse copy: level 0
      if (glm::any(glm::lessThan(level->dims(), dims))) return nullptr;  // not this level's grid
    }
    if (coarse_masks_.size() >= kMaxCoarseMasks) {
      coarse_masks_.erase(std::min_element(coarse_masks_.begin(), coarse_masks_.end(),
                                           [](const CoarseMask& a, const CoarseMask& b) { return a.last_use < b.last_use; }));
    }
    coarse_masks_.push_back(CoarseMask{base, dims, std::move(level), {}, ++coarse_clock_});
    return &coarse_masks_.back();
  }

  // Brings this frame's bricked selections to the level `shown`: brick_masks_ become coarse copies,
  // and when the level is drawn whole, their textures go into overlay_textures_. False when a mask
  // does not reduce to the level's grid (file levels of other sizes).
  bool coarse_selection(GlState& gl, const core::Timepoint& shown, const FrameSetup& frame) {
    if (shown.channels.empty() || !shown.channels.front()) return false;
    const glm::ivec3 dims = shown.channels.front()->dims();
    const bool whole = !(gl.bricks->wants(shown) && BrickRenderer::supports(frame, true));
    for (std::size_t c = 0; c < brick_masks_.size(); ++c) {
      if (!brick_masks_[c]) continue;
      CoarseMask* m = coarse_mask(brick_masks_[c], dims);
      if (m == nullptr) return false;
      brick_masks_[c] = m->mask;
      if (!whole) continue;
      if (!m->texture) {
        m->texture = gpu::Texture::create(GL_TEXTURE_3D);
        glTextureStorage3D(m->texture.id(), 1, GL_R8, dims.x, dims.y, dims.z);
        glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
        glTextureSubImage3D(m->texture.id(), 0, 0, 0, 0, dims.x, dims.y, dims.z, GL_RED, GL_UNSIGNED_BYTE,
                            m->mask->bytes().data());
      }
      if (overlay_textures_.size() <= c) overlay_textures_.resize(c + 1);
      overlay_textures_[c].selection_mask = m->texture.id();
      gl_masks_ = true;
    }
    if (whole) bricked_masks_ = false;
    return true;
  }

  bool has_bricked_selection(std::uint64_t key) const {
    auto it = compute_.find(key);
    if (it == compute_.end()) return false;
    for (const auto& o : it->second.overlays) {
      if (o.selection_bricks || o.label_bricks) return true;
    }
    return false;
  }

  std::size_t gpu_budget_bytes() const {
    const std::size_t total = options_.gpu_budget_mb * 1024u * 1024u;
    if (total == 0) return 0;
    std::size_t reserved = 0;
    for (const auto& [key, bytes] : reserved_gpu_) reserved += bytes;
    return std::max<std::size_t>(1, total - std::min(total, reserved));
  }

  // After a drawn frame (one view or a tiled layout): skip, texture, layer-cache and brick counters.
  void note_frame_stats(GlState& gl, int skipped_channels) {
    std::lock_guard lock(stats_mutex_);
    stats_.channels_skipped += static_cast<std::uint64_t>(skipped_channels);
    stats_.texture_uploads = gl.textures->uploads();
    stats_.texture_evictions = gl.textures->evictions();
    stats_.texture_bytes = gl.textures->bytes();
    const auto& counts = gl.renderer->last_counts();
    note_layer_counts(counts.layers_cast, counts.layers_reused);
    stats_.layer_cache_bytes = gl.renderer->layer_cache_bytes() + gl.bricks->layer_cache_bytes();
    note_brick_stats(gl);
  }

  // Caller holds stats_mutex_. One frame's layer casts and cached layers (either path).
  void note_layer_counts(int cast, int reused) {
    stats_.layers_cast += static_cast<std::uint64_t>(cast);
    stats_.layers_reused += static_cast<std::uint64_t>(reused);
    if (cast == 0 && reused > 0) ++stats_.frames_2d_only;
  }

  // Caller holds stats_mutex_.
  void note_brick_stats(const GlState& gl) {
    const BrickRenderer& bricks = *gl.bricks;
    const BrickCacheStats c = bricks.cache_stats();
    const BrickFrameStats& f = bricks.frame_stats();
    stats_.brick_uploads = c.uploads;
    stats_.brick_evictions = c.evictions;
    stats_.brick_upload_bytes = c.upload_bytes;
    stats_.brick_bytes = c.bytes;
    stats_.brick_peak_bytes = c.peak_bytes;
    stats_.brick_over_budget = c.over_budget;
    stats_.brick_texture_reuses = c.texture_reuses;
    stats_.host_brick_reads = c.host_reads;
    stats_.host_brick_read_errors = c.host_read_errors;
    stats_.host_brick_bytes = c.host_bytes;
    stats_.host_brick_peak_bytes = c.host_peak_bytes;
    stats_.brick_loader_requests = c.loader_requests;
    stats_.brick_loader_prefetch_hits = c.loader_prefetch_hits;
    stats_.brick_loader_drops = c.loader_drops;
    stats_.brick_loader_waits = c.loader_waits;
    stats_.brick_loader_wait_us = c.loader_wait_us;
    stats_.bricked_frames = f.bricked_frames;
    stats_.bricks_drawn = f.bricks_drawn;
    stats_.bricks_culled = f.bricks_culled;
    stats_.brick_passes_skipping = f.skipping_passes;
    const OccupancyCounts whole = gl.renderer->occupancy_counts();
    const OccupancyCounts bricked = bricks.occupancy_counts();
    stats_.occupancy_builds = whole.builds + bricked.builds;
    stats_.occupancy_reuses = whole.reuses + bricked.reuses;
    // The whole path adds its skipped samples per frame; the bricked path's count is cumulative.
    stats_.samples_skipped += f.samples_skipped - brick_samples_skipped_noted_;
    brick_samples_skipped_noted_ = f.samples_skipped;
  }

  // SPEC §3 several views tiled into one frame: each view drawn at its tile's size (caching its
  // own layer images under the key) and blitted into place.
  void begin_tiled(GlState& gl, std::uint64_t key, RenderJob job, Clock::time_point start) {
    if (auto s = core::validate_views(job.scene); !s) return fail(job, s.error());
    if (job.raw_max_channel >= 0) {
      return fail(job, core::make_error(core::ErrorCode::kInvalidArgument, "raw projections render one view"));
    }
    const int views = core::view_count(job.scene.layout);
    const std::uint64_t overlays_of = overlay_source(key, job);
    std::array<FrameSetup, core::kMaxViews> frames;
    std::array<core::ViewTile, core::kMaxViews> tiles;
    for (int v = 0; v < views; ++v) {
      const auto index = static_cast<std::size_t>(v);
      tiles[index] = core::view_tile(job.scene.layout, v, job.width, job.height);
      // make_frame_setup reads scene.view: swap the view in (no copy of the scene per frame).
      if (v > 0) std::swap(job.scene.view, job.scene.extra_views[index - 1]);
      auto frame = make_frame_setup(job.timepoint.get(), job.scene, tiles[index].width, tiles[index].height);
      if (v > 0) std::swap(job.scene.view, job.scene.extra_views[index - 1]);
      if (!frame) return fail(job, frame.error());
      frames[index] = std::move(frame.value());
      apply_key_overlays(overlays_of, frames[index]);  // overlay_textures_ depend on the key only: same for every view
    }
    if (in_flight_.empty() && reuse_last_frame(key, job, frames.data(), views, start)) return;
    // A volume drawn in bricks: every view through the bricked path when it can draw them all (as
    // for one view, other frames take whole textures).
    const bool masks_bricked = bricked_masks_ && !gl_masks_;
    const bool labels_bricked = brick_labels_.ids != nullptr;
    const bool bricked = gl.bricks->wants(*job.timepoint) &&
                         std::all_of(frames.begin(), frames.begin() + views, [&](const FrameSetup& f) {
                           return BrickRenderer::supports(f, masks_bricked, labels_bricked);
                         });
    const std::vector<ChannelTexture>* textures = nullptr;
    if (bricked) {
      share_gpu_budget(gl, gpu_budget_bytes(), nullptr);
    } else {
      share_gpu_budget(gl, gpu_budget_bytes(), job.timepoint.get());
      auto whole = gl.textures->textures(job.timepoint);
      if (!whole) return fail(job, whole.error());
      textures = whole.value();
      gl.textures->evict(job.timepoint.get());
    }
    if (auto s = gl.renderer->begin_tiled(job.width, job.height); !s) {
      note_gl_error();
      return fail(job, s.error());
    }
    int skipped = 0;
    for (int v = 0; v < views; ++v) {
      const auto index = static_cast<std::size_t>(v);
      const core::ViewTile& tile = tiles[index];
      if (bricked) {
        if (auto drawn = gl.bricks->draw(frames[index], job.timepoint, brick_masks_, brick_labels_, key, v); !drawn) {
          note_bricked_failure(gl, drawn.error());
          return fail(job, drawn.error());
        }
        const auto& counts = gl.bricks->last_counts();
        gl.renderer->blit_tile_from(gl.bricks->output_framebuffer(), tile.width, tile.height, tile.x, tile.y,
                                    counts.layers_cast, counts.layers_reused);
      } else {
        if (auto drawn = gl.renderer->draw(key, job.timepoint, frames[index], *textures, overlay_textures_, v); !drawn) {
          note_gl_error();
          return fail(job, drawn.error());
        }
        gl.renderer->blit_tile(tile.x, tile.y);
      }
      skipped += frames[index].skipped_channels;
    }
    gl.renderer->end_tiled();
    const int slot = gl.readback->free_slot();
    if (auto s = gl.readback->start(slot, gl.renderer->output_framebuffer(), job.width, job.height); !s) {
      note_gl_error();
      return fail(job, s.error());
    }
    note_frame_stats(gl, skipped);
    InFlight f{key, std::move(job), std::move(frames[0]), slot, start, {}};
    f.views = views;
    for (int v = 1; v < views; ++v) f.extra_frames[static_cast<std::size_t>(v - 1)] = std::move(frames[static_cast<std::size_t>(v)]);
    in_flight_.push_back(std::move(f));
  }

  void complete(GlState& gl, InFlight done) {
    auto image = gl.readback->finish(done.slot, *pool_);
    if (!image) return fail(done.job, image.error());
    if (gpu::take_gl_error() != GL_NO_ERROR) note_gl_error();
    image.value()->bottom_up = true;
    image.value()->scene_revision = done.job.scene.revision;
    image.value()->render_ms = ms_since(done.start);
    image.value()->raw = std::move(done.raw);
    image.value()->level = done.level;
    std::shared_ptr<const RenderedImage> finished(std::move(image.value()));
    if (!queue_.closed()) {
      // Bounded even if a caller never forgets its keys.
      if (last_frames_.size() >= kMaxRememberedFrames && !last_frames_.contains(done.key)) last_frames_.erase(last_frames_.begin());
      last_frames_[done.key] =
          LastFrame{done.job.timepoint, std::move(done.frame), done.views, std::move(done.extra_frames), finished};
    }
    {
      std::lock_guard lock(stats_mutex_);
      ++stats_.frames;
    }
    auto on_done = std::move(done.job.on_done);
    done.job = RenderJob{};
    on_done(std::move(finished));
  }

  void note_gl_error() {
    std::lock_guard lock(stats_mutex_);
    ++stats_.gl_errors;
  }

  // A bricked draw that failed: a GL error counts as one; a brick that could not be read from
  // disk (a streamed channel) does not, and its read error shows in the brick counters.
  void note_bricked_failure(GlState& gl, const core::Error& error) {
    std::lock_guard lock(stats_mutex_);
    if (error.code == core::ErrorCode::kGpu) ++stats_.gl_errors;
    note_brick_stats(gl);
  }

  RenderThreadOptions options_;
  JobQueue<RenderJob> queue_;
  std::shared_ptr<ImagePool> pool_;
  GpuInfo info_;
  std::vector<InFlight> in_flight_;  // render thread only; at most Readback::kSlots, reserved up front
  std::map<std::uint64_t, LastFrame> last_frames_;  // render thread only; one per key
  std::map<std::uint64_t, ComputeKey> compute_;     // render thread only
  std::vector<OverlayTextures> overlay_textures_;   // render thread only: this frame's overlays
  std::vector<bool> has_mask_;                      // render thread only: scratch of apply_key_overlays
  struct BorrowedOverlays {
    std::uint64_t lender = 0;
    std::uint64_t generation = 0;
  };
  std::map<std::uint64_t, BorrowedOverlays> borrowed_overlays_;  // render thread only; by borrowing key
  std::uint64_t compute_generations_ = 0;                       // render thread only
  // This frame's selections of bricked channels (by channel; render thread only, cleared per frame).
  std::vector<std::shared_ptr<const core::Volume>> brick_masks_;
  bool gl_masks_ = false;       // this frame has selection masks as whole GL textures
  bool bricked_masks_ = false;  // ... and as host masks for the bricked path
  BrickLabels brick_labels_;    // this frame's labels held as host IDs (render thread only, per frame)
  std::map<std::uint64_t, std::size_t> reserved_gpu_;  // render thread only: GPU bytes held by compute jobs, by key
  std::vector<CoarseMask> coarse_masks_;  // render thread only, at most kMaxCoarseMasks
  std::uint64_t coarse_clock_ = 0;
  std::uint64_t last_compute_key_ = 0;
  std::mutex compute_mutex_;  // guards the three below
  std::vector<std::pair<std::uint64_t, ComputeJob>> compute_inbox_;
  static constexpr std::uint64_t kAllJobs = ~std::uint64_t{0};
  std::vector<std::pair<std::uint64_t, std::uint64_t>> compute_cancels_;  // (key, job id); bounded like forgotten_
  std::map<std::uint64_t, std::size_t> compute_counts_;  // queued + running jobs per key
  std::mutex forgotten_mutex_;
  std::vector<std::uint64_t> forgotten_;  // keys forgotten by other threads, bounded
  mutable std::mutex stats_mutex_;
  RenderStats stats_;
  std::uint64_t brick_samples_skipped_noted_ = 0;  // BrickFrameStats::samples_skipped already in stats_
  std::thread thread_;
  VolumeRenderer* renderer_ = nullptr;  // render thread only: gl.renderer while the loop runs
  BrickRenderer* bricks_ = nullptr;     // render thread only: gl.bricks while the loop runs
};

}  // namespace

core::Result<std::unique_ptr<RenderThread>> RenderThread::start(const RenderThreadOptions& options) {
  auto thread = std::make_unique<GlRenderThread>(options);
  if (auto s = thread->launch(); !s) return s.error();
  return std::unique_ptr<RenderThread>(std::move(thread));
}

}  // namespace fluocast::render
