#pragma once
// The live service's label jobs as render-thread compute jobs (render/compute.hpp), built here so
// the session holds only type-erased jobs and plain data: a Brainbow/tracking run in 12 ms GPU
// slices whose result (labels, components, colours, tracks) is handed back as plain data while the
// shown timepoint's LabelTextures stay on the render thread as the key's "labels" resource and
// channel overlay; and a one-slice job that changes how that label set is shown.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "core/dataset.hpp"
#include "label/brainbow.hpp"
#include "label/live_result.hpp"
#include "label/sparse_tracking.hpp"
#include "label/tracking.hpp"
#include "render/render_thread.hpp"

namespace fluocast::label {

struct LiveJobRequest {
  std::uint64_t set_id = 0;  // names the label set; display jobs for older sets do nothing
  std::shared_ptr<core::Dataset> dataset;
  std::shared_ptr<const core::Timepoint> loaded;  // a timepoint already in memory (used when in range)
  int channel = 0;
  int first_timepoint = 0;
  int last_timepoint = 0;  // == first for Brainbow
  int shown_timepoint = 0;  // whose labels are uploaded for display
  bool tracking = false;
  bool mip_shaded = false;
  BrainbowParams params;
  TrackParams track;
  double slice_budget_ms = 12.0;
  // Set from any thread: the job ends at its next slice (other compute jobs of the key go on).
  std::shared_ptr<std::atomic<bool>> cancelled;
};

struct LiveJobCallbacks {
  // On the render thread; hand off only (post to a strand).
  std::function<void(const LiveProgress&)> on_progress;
  std::function<void(LiveLabelResult result, std::size_t shown_index)> on_finished;
  std::function<void(core::Status)> on_done;  // the compute job's end (ok also after a cancel)
  // Tracking only: when its whole label volumes do not fit (the GPU budget, or every timepoint's
  // labels over kMaxLiveTrackingBytes) the job ends without a result and calls this with why,
  // instead of failing, so the caller can track sparsely (sparse_tracking.hpp). Unset: it fails.
  std::function<void(core::Error)> on_too_large;
};

render::ComputeJob make_live_label_job(LiveJobRequest request, LiveJobCallbacks callbacks);

// One timepoint of a sparse tracking run (sparse_tracking.hpp, issue #9 p5) labelled by Synthetic
// Brainbow on the render thread in GPU slices, as RunBrainbow labels such a channel: whole when it
// is in memory and its label volumes fit the GPU budget, else tile by tile (TiledBrainbowRun, the
// largest tile core whose box the budget grants; a streamed channel's tiles are read on a reader
// thread). The reservation ends with the job.
struct TimepointLabelRequest {
  std::shared_ptr<const core::Volume> channel;
  BrainbowParams params;
  double slice_budget_ms = 12.0;
  // Set from any thread: the job ends at its next slice with kCancelled.
  std::shared_ptr<std::atomic<bool>> cancelled;
};
struct TimepointLabelCallbacks {
  std::function<void(double)> on_progress;  // render thread: the fraction of this timepoint; hand off only
  // Exactly once: the labels (none when no voxel reaches the threshold) or why not; kCancelled also
  // when the renderer drops the job unrun (it stopped, or the key was forgotten).
  std::function<void(core::Result<SparseLabels>)> on_labelled;
};
render::ComputeJob make_timepoint_label_job(TimepointLabelRequest request, TimepointLabelCallbacks callbacks);

// The labeller of track_sparse for a channel that cannot be tracked in whole label volumes: each
// timepoint is a make_timepoint_label_job handed to `submit` (the session's key on the render
// thread), awaited on the calling thread (neither the render thread nor a strand). Progress is
// forwarded from there; a false progress cancels the job and returns kCancelled at once.
using ComputeSubmit = std::function<void(render::ComputeJob)>;
SparseLabeller render_thread_labeller(ComputeSubmit submit, BrainbowParams params, double slice_budget_ms = 12.0);

struct LabelDisplay {
  std::uint64_t set_id = 0;
  bool show = true;
  std::uint32_t highlighted = 0;  // 0 = none
  bool mip_shaded = false;
};
render::ComputeJob make_label_display_job(LabelDisplay display, std::function<void(core::Status)> on_done);

// Shows another timepoint's labels of the same set (the time slider moving over a tracking run):
// uploads `labels` in place of the set's textures and publishes them with `display`; a null
// `labels` (a timepoint outside the set's range) hides the set instead. Does nothing when a
// newer set has replaced this one. The volume is shared, not copied: the session keeps it.
render::ComputeJob make_label_timepoint_job(LabelDisplay display, std::shared_ptr<const LabelVolume> labels,
                                            std::vector<Rgb8> lookup, std::function<void(core::Status)> on_done);
// The same for a set tracked sparsely (a channel streamed from disk or over the GPU budget): the
// timepoint's renamed IDs as host IDs (a bricked channel) or expanded into a texture.
render::ComputeJob make_sparse_label_timepoint_job(LabelDisplay display, std::shared_ptr<const render::HostLabelIds> labels,
                                                   std::vector<Rgb8> lookup, std::function<void(core::Status)> on_done);

// Shows a label set computed off the render thread (components of a selection, issue #9 p5) on
// `channel`, replacing the key's previous set: whole IDs (`dense`: a texture, or host IDs when
// `timepoint` is drawn in bricks) or the painted bricks' IDs (`sparse`: a streamed channel, drawn
// in bricks; a channel on the whole path gets them expanded into a texture). Nothing is shown when
// `cancelled` is set by then.
struct LabelSetUpload {
  std::uint64_t set_id = 0;
  int channel = 0;
  std::shared_ptr<const core::Timepoint> timepoint;
  std::shared_ptr<const LabelVolume> dense;
  std::shared_ptr<const render::HostLabelIds> sparse;
  std::vector<Rgb8> lookup;
  bool mip_shaded = false;
  std::shared_ptr<std::atomic<bool>> cancelled;
};
render::ComputeJob make_label_set_job(LabelSetUpload upload, std::function<void(core::Status)> on_done);

}  // namespace fluocast::label
