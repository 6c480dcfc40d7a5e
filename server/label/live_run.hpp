#pragma once
// What the live service runs for issue #8 on the render thread: Synthetic Brainbow of one volume,
// or tracking over a range of timepoints (Brainbow per timepoint, then ID matching), advanced by
// step(budget_ms) between frames. Each step issues GPU iterations until the budget is spent (timed
// with glFinish, so the budget is real GPU time and a frame never waits long behind a label job);
// finish() does the CPU analysis: compact IDs (Brainbow) or track IDs, per-ID statistics and the
// neighbour-distinct colour table. Cancelling = destroying the run (on the GL thread).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "gpu/shader_library.hpp"
#include "label/components.hpp"
#include "label/gpu_label_job.hpp"
#include "label/live_result.hpp"
#include "label/palette.hpp"
#include "label/tracking.hpp"

namespace fluocast::label {

// Live tracking keeps every timepoint's labels (to show any of them); beyond this it is refused
// with a pointer to `fluocast track`.
inline constexpr std::uint64_t kMaxLiveTrackingBytes = 1ull << 30;
// kResourceExhausted when timepoints first..last of `voxels` each are over that bound.
core::Status check_live_tracking_bytes(std::size_t voxels, int first, int last);

// The iterations of the next GPU slice, aimed at `budget_ms` from the last slice's `elapsed_ms`
// (at least one, at most 64, changing by at most 2x per slice).
int next_slice_iterations(int iterations, double elapsed_ms, double budget_ms);

class LiveLabelRun {
 public:
  // Loads timepoint t's channel volume (called on the GL thread, once per timepoint).
  using VolumeSource = std::function<core::Result<std::shared_ptr<const core::Volume>>(int t)>;

  static core::Result<LiveLabelRun> brainbow(gpu::ShaderLibrary& shaders, std::shared_ptr<const core::Volume> volume,
                                             int timepoint, BrainbowParams params);
  static core::Result<LiveLabelRun> tracking(gpu::ShaderLibrary& shaders, VolumeSource source, int first, int last,
                                             BrainbowParams params, TrackParams track);

  LiveLabelRun(LiveLabelRun&&) noexcept = default;
  LiveLabelRun& operator=(LiveLabelRun&&) noexcept = default;

  core::Result<LiveProgress> step(double budget_ms);
  // After step() reported finished: the analysed result (the run is spent afterwards).
  core::Result<LiveLabelResult> finish();

 private:
  LiveLabelRun() = default;
  core::Status start_timepoint();
  core::Status end_timepoint();

  gpu::ShaderLibrary* shaders_ = nullptr;
  VolumeSource source_;
  BrainbowParams params_;
  bool tracking_ = false;
  int first_ = 0;
  int last_ = 0;
  int t_ = 0;
  int iterations_per_step_ = 1;
  std::shared_ptr<const core::Volume> volume_;  // of timepoint t_
  std::unique_ptr<GpuLabelJob> job_;
  std::unique_ptr<Tracker> tracker_;
  LiveLabelResult result_;
  bool finished_ = false;
};

}  // namespace fluocast::label
