#pragma once
// Synthetic Brainbow in tiles on the render thread (issue #9 p5): label::TiledBrainbow's tiles,
// each labelled by a GpuLabelJob in GPU-time-bounded slices (glFinish-timed, like LiveLabelRun),
// so frames keep coming. A streamed channel's tile boxes are read from disk on a reader thread,
// one tile ahead of the GPU: the render thread never waits on a file read (a slice that finds the
// next tile still being read waits at most 2 ms for it and returns). GPU memory: one tile box at a time
// (brainbow_gpu_bytes of the box); the caller reserves it in the GPU budget.
//
// What the "track" helper and the live job call to label one timepoint of one channel:
//   auto run = TiledBrainbowRun::create(shaders, channel, params, options);   // GL thread
//   while (!(p = run->step(12.0))->finished) { ... next slice ... }
//   TiledBrainbowResult r = *run->finish();   // sparse IDs + ComponentTable + colours
// Cancelling is destroying the run (on the GL thread); a read in flight finishes on its thread
// and is dropped.
#include <future>
#include <memory>
#include <optional>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "gpu/shader_library.hpp"
#include "label/gpu_label_job.hpp"
#include "label/tiled_brainbow.hpp"

namespace fluocast::label {

struct TiledProgress {
  double fraction = 0.0;
  std::size_t tiles_done = 0;  // labelled or skipped
  std::size_t tiles_total = 0;
  bool finished = false;
};

class TiledBrainbowRun {
 public:
  static core::Result<std::unique_ptr<TiledBrainbowRun>> create(gpu::ShaderLibrary& shaders,
                                                               std::shared_ptr<const core::Volume> channel,
                                                               BrainbowParams params, TiledBrainbowOptions options);
  ~TiledBrainbowRun();
  TiledBrainbowRun(const TiledBrainbowRun&) = delete;
  TiledBrainbowRun& operator=(const TiledBrainbowRun&) = delete;

  // One slice: about budget_ms of GPU iterations on the current tile (GL thread).
  core::Result<TiledProgress> step(double budget_ms);
  // After step() reported finished.
  core::Result<TiledBrainbowResult> finish();

 private:

  TiledBrainbowRun() = default;
  core::Status start_read();  // the next tile's read (none left: read_ stays null)
  core::Status start_tile();  // a read tile becomes the GPU job

  gpu::ShaderLibrary* shaders_ = nullptr;
  std::unique_ptr<TiledBrainbow> tiles_;
  std::optional<std::future<core::Result<TileIntensity>>> read_;  // the next tile, being read or read
  bool all_given_ = false;
  std::optional<TileIntensity> current_;
  std::unique_ptr<GpuLabelJob> job_;
  int iterations_per_step_ = 1;
  bool finished_ = false;
};

}  // namespace fluocast::label
