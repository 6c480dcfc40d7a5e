#pragma once
// Paint selection in the live service: compute jobs for the render thread (render/compute.hpp)
// built from plain data, so the session never touches GL. One resource per render key
// ("segment.selection") holds the BrushEngine, one MaskVolume and one MaskHistory per channel and
// the stroke in progress; the key's overlays point the ray caster at the masks (SPEC §6 tint).
//
// A streamed channel's selection is sparse (bricks where something is selected): strokes read the
// channel only in their working box, statistics are sums over the mask's bricks, and the mask
// handed back (SelectionOutcome::mask) is a streamed u8 volume over it (read it with read_box).
//
// A stroke job runs `iterations_per_slice` diffusion iterations per slice, reports progress after
// each, and on success records the previous mask for undo, publishes the overlay and hands back a
// host copy of the new mask (persistence, export, extract). Errors and cancellation leave the
// mask, its history and the overlay exactly as they were.
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/scene.hpp"
#include "render/render_thread.hpp"
#include "segment/brush.hpp"
#include "segment/mask_history.hpp"
#include "segment/mask_stats.hpp"

namespace fluocast::segment {

// The selection of one channel after a job.
struct SelectionOutcome {
  int channel = 0;
  MaskStats stats;
  int iterations = 0;
  bool converged = false;
  std::size_t changed_voxels = 0;
  std::size_t undo_steps = 0;
  std::size_t redo_steps = 0;
  std::shared_ptr<const core::Volume> mask;  // host copy (u8) after the job
};
using SelectionDone = std::function<void(core::Result<SelectionOutcome>)>;

struct SelectionProgress {
  int iterations_done = 0;
  int iterations_total = 0;
  double fraction() const {
    return iterations_total <= 0 ? 0.0 : static_cast<double>(iterations_done) / iterations_total;
  }
};

// Host memory of selections on streamed channels (issue #9: timepoints larger than the host
// budget). Their masks are sparse (segment/sparse_mask.hpp); a stroke or command that would need
// more is refused with a clear error and the selection is left as it was.
struct StreamedSelectionLimits {
  std::size_t max_mask_bytes = std::size_t{256} << 20;  // the current mask's bricks (history fits beside it)
  std::size_t max_box_bytes = std::size_t{512} << 20;   // one stroke's working box: channel voxels + 2 mask bytes
};

struct StrokeSpec {
  std::shared_ptr<const core::Timepoint> timepoint;
  int channel = 0;
  core::ChannelParams tf;  // the channel's transfer function as displayed
  StrokeRequest request;   // validated
  // The scene the stroke's view showed (its tones as displayed). When its 2D tone mapping is
  // active for `channel` and `request` carries no weight map, the job's first slice renders the
  // tone-mapping weight map from it (weight_map.hpp) with the request's camera and viewport.
  std::optional<core::Scene> weight_scene;
  int iterations_per_slice = 4;
  MaskHistoryLimits history;
  StreamedSelectionLimits streamed;
};

// Both callbacks run on the render thread: hand off only (post to a strand).
render::ComputeJob make_stroke_job(StrokeSpec spec, std::function<void(const SelectionProgress&)> on_progress,
                                   SelectionDone on_done);

enum class MaskCommand {
  kUndo,     // back one stroke (kNotFound when there is none)
  kRedo,
  kClear,    // undoable
  kRestore,  // replace the mask with `restore` (a stored mask at session start), no history
  kQuery,    // statistics and the host copy, no change
};

struct MaskCommandSpec {
  std::shared_ptr<const core::Timepoint> timepoint;
  int channel = 0;
  MaskCommand command = MaskCommand::kQuery;
  std::shared_ptr<const core::Volume> restore;
  MaskHistoryLimits history;
  StreamedSelectionLimits streamed;
};

render::ComputeJob make_mask_command_job(MaskCommandSpec spec, SelectionDone on_done);

}  // namespace fluocast::segment
