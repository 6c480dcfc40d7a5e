#pragma once
// The GPU paint-selection engine (SPEC §6). Lives on the render thread: it takes the current GL
// context as given and creates its programs and scratch volumes there. A stroke runs as a
// StrokeJob in slices (run(n) = at most n diffusion iterations), so the render thread can draw
// frames in between, report progress and cancel; the channel's mask changes only in finish(),
// so a cancelled or failed stroke leaves it exactly as it was.
//
// Per stroke: validate → rasterize the stroke (CPU) → list the 8³ bricks it can reach (CPU) →
// seed pass (GPU: projection, TF value, stopping function g, seeds) → N diffusion iterations
// (GPU, ping-pong or in place) → combine into the mask (replace / subtract) → read the mask back
// and report statistics.
#include <cstdint>
#include <memory>
#include <vector>

#include "core/result.hpp"
#include "core/scene.hpp"
#include "gpu/gl_objects.hpp"
#include "gpu/shader_library.hpp"
#include "segment/brush.hpp"
#include "segment/gpu_volumes.hpp"
#include "segment/mask_stats.hpp"

namespace fluocast::segment {

enum class DiffusionUpdate : std::uint8_t {
  kJacobi,   // ping-pong between two work masks: deterministic, equals the CPU twin
  kInPlace,  // one work mask updated asynchronously (FluoRender); at least as far per iteration
};

struct EngineOptions {
  DiffusionUpdate update = DiffusionUpdate::kJacobi;
  // Stop early once an iteration changes no voxel (checked once per run() slice).
  bool stop_when_converged = true;
  // Skip bricks whose brick neighbourhood did not change in the previous iteration (exact: the
  // result is the same, only faster once most of the region has settled).
  bool skip_settled_bricks = true;
};

// Batch growth from 3D seed points (`fluocast segment`): no stroke, the whole unclipped volume is
// the outer region, seeds are voxels. Radii and pressure settings of `brush` are unused.
struct SeedGrowthRequest {
  BrushSettings brush;
  std::vector<glm::ivec3> seeds;
  std::vector<ClipPlane> clip_planes;
};

struct StrokeProgress {
  int iterations_done = 0;
  int iterations_total = 0;
  std::uint32_t last_changed_voxels = 0;  // voxels the last iteration of the slice changed
  std::uint32_t last_bricks_run = 0;      // bricks it ran (the rest were skipped as settled)
  bool converged = false;
  bool done = false;
  double fraction() const {
    return done || iterations_total == 0 ? 1.0 : static_cast<double>(iterations_done) / iterations_total;
  }
};

struct StrokeResult {
  MaskStats stats;                 // of the channel's mask after the stroke
  std::size_t changed_voxels = 0;  // mask voxels the stroke changed
  std::size_t active_bricks = 0;   // 8³ bricks the stroke's passes visited
  int iterations = 0;
  bool converged = false;
};

class BrushEngine;

class StrokeJob {
 public:
  StrokeJob() = default;
  StrokeJob(StrokeJob&& other) noexcept;
  StrokeJob& operator=(StrokeJob&& other) noexcept;
  StrokeJob(const StrokeJob&) = delete;
  StrokeJob& operator=(const StrokeJob&) = delete;
  ~StrokeJob();  // an unfinished job is cancelled

  // Up to max_iterations more diffusion iterations (a slice of the render thread's time).
  core::Result<StrokeProgress> run(int max_iterations);
  const StrokeProgress& progress() const { return progress_; }
  bool done() const { return progress_.done; }
  // Combines the result into the mask, reads it back (mask.host()) and reports statistics.
  // Needs done(); `channel` (optional, host copy) adds the mean intensity to the statistics.
  core::Result<StrokeResult> finish(const core::Volume* channel = nullptr);
  // Drops the stroke; the mask stays as it was before begin.
  void cancel();

 private:
  friend class BrushEngine;
  void release();
  BrushEngine* engine_ = nullptr;
  MaskVolume* mask_ = nullptr;
  BrushType type_ = BrushType::kSelect;
  StrokeProgress progress_;
  std::size_t brick_count_ = 0;
  glm::ivec3 region_lo_{0};    // voxel box holding the listed bricks
  glm::ivec3 region_size_{0};
};

class BrushEngine {
 public:
  // Compiles the programs (needs a current GL 4.5 context).
  static core::Result<std::unique_ptr<BrushEngine>> create(gpu::ShaderLibrary& shaders, EngineOptions options = {});
  BrushEngine(const BrushEngine&) = delete;
  BrushEngine& operator=(const BrushEngine&) = delete;
  ~BrushEngine();

  // Starts a stroke on `mask` (one channel's selection) painted over `channel` displayed with the
  // transfer function `tf`. Bad input → kInvalidArgument and nothing changes. One job at a time
  // per engine (it owns the scratch volumes): a second begin while one runs → kUnsupported.
  // `mask`, `channel` and the engine must outlive the job.
  core::Result<StrokeJob> begin_stroke(MaskVolume& mask, const ChannelTexture& channel, const core::ChannelParams& tf,
                                       const StrokeRequest& request);
  core::Result<StrokeJob> begin_seed_growth(MaskVolume& mask, const ChannelTexture& channel,
                                            const core::ChannelParams& tf, const SeedGrowthRequest& request);

  const EngineOptions& options() const { return options_; }
  // Frees the scratch volumes (kept between strokes of one size otherwise); no-op while a job runs.
  // Strokes on bricked volumes call it, since each stroke's working box has its own size and the
  // GPU budget should not carry idle scratch.
  void release_scratch();
  // GPU bytes per voxel of the scratch volumes a stroke allocates over its box.
  static std::size_t scratch_bytes_per_voxel();

 private:
  friend class StrokeJob;
  struct Programs {
    const gpu::ShaderProgram* seed = nullptr;
    const gpu::ShaderProgram* diffuse = nullptr;
    const gpu::ShaderProgram* erase = nullptr;
    const gpu::ShaderProgram* select_bricks = nullptr;
    const gpu::ShaderProgram* finalize_bricks = nullptr;
  };
  BrushEngine(Programs programs, EngineOptions options);

  struct SeedPass;
  core::Status prepare_scratch(glm::ivec3 dims);
  void upload_bricks(const std::vector<glm::ivec3>& bricks);
  void run_seed_pass(const SeedPass& pass);
  struct IterationCounts {
    std::uint32_t changed_voxels = 0;
    std::uint32_t bricks_run = 0;
  };
  IterationCounts run_iteration(bool read_counter);
  void dispatch_bricks() const;
  void select_unsettled_bricks();
  core::Status combine_into(MaskVolume& mask, BrushType type);

  Programs programs_;
  EngineOptions options_;
  bool busy_ = false;
  glm::ivec3 dims_{0};
  std::size_t brick_count_ = 0;
  glm::ivec3 region_lo_{0};
  glm::ivec3 region_size_{0};
  gpu::Texture work_[2];  // R8 work masks; work_[current_] holds the newest iterate
  int current_ = 0;
  gpu::Texture stop_;     // R16 stopping function g
  gpu::Texture stroke_;   // R8UI stroke raster
  glm::ivec2 stroke_size_{0};
  gpu::Texture weights_;  // R32F weight map (1×1 of 1.0 when none)
  glm::ivec2 weights_size_{0};
  gpu::Buffer bricks_;
  std::size_t bricks_capacity_ = 0;
  gpu::Buffer active_;  // indirect dispatch arguments + the unsettled bricks of this iteration
  gpu::Buffer counter_;
  gpu::Buffer brick_flags_[2];  // per grid brick: changed in the previous / current iteration
  int flags_before_ = 0;
  glm::ivec3 grid_{0};
  gpu::Buffer tf_block_;
};

// The SPEC §2 transfer-function block (std140 ChannelTf of shaders/transfer_function.glsl).
std::vector<float> pack_channel_tf(const core::ChannelParams& tf, double intensity_scale);

}  // namespace fluocast::segment
