#include "segment/live_selection.hpp"

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "render/compute.hpp"
#include "segment/brush_engine.hpp"
#include "segment/gpu_volumes.hpp"
#include "segment/weight_map.hpp"

namespace fluocast::segment {

namespace {

constexpr std::string_view kResourceName = "segment.selection";

struct ChannelSelection {
  std::optional<MaskVolume> mask;
  MaskHistory history;
};

// Lives on the render thread (destroyed there, with the context current).
struct SelectionResource final : render::GpuResource {
  std::unique_ptr<BrushEngine> engine;
  std::vector<ChannelSelection> channels;
  // The stroke in progress and the job it belongs to; a job that was cancelled leaves it behind,
  // and the next job drops it (jobs of one key run one at a time).
  std::optional<StrokeJob> stroke;
  std::uint64_t stroke_ticket = 0;  // of the job that owns `stroke`
};

core::Error invalid(std::string message) { return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message)); }

core::Result<SelectionResource*> resource(render::ComputeContext& ctx) {
  if (auto* existing = dynamic_cast<SelectionResource*>(ctx.resource(kResourceName))) return existing;
  auto engine = BrushEngine::create(ctx.shaders());
  if (!engine) return engine.error();
  auto created = std::make_unique<SelectionResource>();
  created->engine = std::move(*engine);
  SelectionResource* raw = created.get();
  ctx.put_resource(kResourceName, std::move(created));
  return raw;
}

VolumeFrame frame_of(const core::Volume& v) { return VolumeFrame{v.dims(), v.spacing_um()}; }

// The channel's mask, created empty (or re-created when the grid changed) on first use.
core::Result<ChannelSelection*> channel_selection(SelectionResource& r, const core::Timepoint& tp, int channel,
                                                  const MaskHistoryLimits& limits) {
  if (channel < 0 || static_cast<std::size_t>(channel) >= tp.channels.size()) return invalid("no such channel");
  if (r.channels.size() < tp.channels.size()) r.channels.resize(tp.channels.size());
  ChannelSelection& sel = r.channels[static_cast<std::size_t>(channel)];
  const VolumeFrame frame = frame_of(*tp.channels[static_cast<std::size_t>(channel)]);
  if (!sel.mask || sel.mask->frame().dims != frame.dims || sel.mask->frame().spacing_um != frame.spacing_um) {
    auto mask = MaskVolume::create(frame);
    if (!mask) return mask.error();
    sel.mask = std::move(*mask);
    sel.history = MaskHistory(limits);
  }
  return &sel;
}

std::shared_ptr<const core::Volume> host_copy(const core::Volume& v) {
  auto copy = std::make_shared<core::Volume>(v.dims(), v.type(), v.spacing_um());
  std::copy(v.bytes().begin(), v.bytes().end(), copy->bytes().begin());
  return copy;
}

void publish(render::ComputeContext& ctx, int channel, const MaskVolume& mask, const MaskStats& stats) {
  // Only the selection field: what other jobs (labels) draw over the channel stays.
  render::ChannelOverlay overlay = ctx.overlay(channel);
  // An empty selection draws nothing: frames go back to the plain ray caster.
  overlay.selection_mask = stats.empty() ? 0 : mask.texture_id();
  ctx.set_overlay(channel, overlay);
}

SelectionOutcome outcome_of(int channel, const ChannelSelection& sel, const MaskStats& stats) {
  SelectionOutcome out;
  out.channel = channel;
  out.stats = stats;
  out.undo_steps = sel.history.undo_steps();
  out.redo_steps = sel.history.redo_steps();
  out.mask = host_copy(sel.mask->host());
  return out;
}

// Shared between the slice and on_done of one job.
struct StrokeState {
  StrokeSpec spec;
  std::function<void(const SelectionProgress&)> on_progress;
  SelectionDone on_done;
  bool started = false;
  std::uint64_t ticket = 0;
  std::shared_ptr<const core::Volume> before;  // the mask before the stroke (undo snapshot)
  std::optional<SelectionOutcome> outcome;
  std::optional<core::Error> error;
};

core::Result<bool> stroke_slice(StrokeState& st, render::ComputeContext& ctx) {
  auto r = resource(ctx);
  if (!r) return r.error();
  SelectionResource& res = **r;
  const core::Timepoint& tp = *st.spec.timepoint;
  auto sel = channel_selection(res, tp, st.spec.channel, st.spec.history);
  if (!sel) return sel.error();
  if (!st.started) {
    if (res.stroke) {
      res.stroke->cancel();  // left by a cancelled job
      res.stroke.reset();
    }
    // What the user sees: V is modulated by the view's tone mapping (SPEC §6). Rendered before
    // the channel texture is looked up, which is valid for the rest of this slice only.
    StrokeRequest& request = st.spec.request;
    if (st.spec.weight_scene && !request.weight_map && tone_mapping_active(*st.spec.weight_scene, st.spec.channel)) {
      auto map = render_weight_map(ctx, st.spec.timepoint, *st.spec.weight_scene, st.spec.channel, request.camera,
                                   request.viewport);
      if (!map) return map.error();
      request.weight_map = std::move(*map);
    }
    auto texture = ctx.channel_texture(st.spec.timepoint, st.spec.channel);
    if (!texture) return texture.error();
    const core::Volume& volume = *tp.channels[static_cast<std::size_t>(st.spec.channel)];
    // Only the seed pass reads the channel, and it runs inside begin_stroke (this slice).
    const ChannelTexture channel = ChannelTexture::borrow(*texture, frame_of(volume), volume.intensity_scale());
    st.before = host_copy((*sel)->mask->host());
    auto job = res.engine->begin_stroke(*(*sel)->mask, channel, st.spec.tf, st.spec.request);
    if (!job) return job.error();
    res.stroke = std::move(*job);
    st.ticket = ++res.stroke_ticket;
    st.started = true;
  }
  if (!res.stroke || res.stroke_ticket != st.ticket) return core::make_error(core::ErrorCode::kCancelled, "stroke was dropped");
  auto progress = res.stroke->run(std::max(1, st.spec.iterations_per_slice));
  if (!progress) {
    res.stroke.reset();
    return progress.error();
  }
  if (st.on_progress) st.on_progress(SelectionProgress{progress->iterations_done, progress->iterations_total});
  if (!progress->done) return false;
  const core::Volume& volume = *tp.channels[static_cast<std::size_t>(st.spec.channel)];
  auto result = res.stroke->finish(&volume);
  res.stroke.reset();
  if (!result) return result.error();
  if (result->changed_voxels > 0) {
    if (auto s = (*sel)->history.record(*st.before); !s) return s.error();
  }
  publish(ctx, st.spec.channel, *(*sel)->mask, result->stats);
  SelectionOutcome out = outcome_of(st.spec.channel, **sel, result->stats);
  out.iterations = result->iterations;
  out.converged = result->converged;
  out.changed_voxels = result->changed_voxels;
  st.outcome = std::move(out);
  return true;
}

}  // namespace

render::ComputeJob make_stroke_job(StrokeSpec spec, std::function<void(const SelectionProgress&)> on_progress,
                                   SelectionDone on_done) {
  auto state = std::make_shared<StrokeState>();
  state->spec = std::move(spec);
  state->on_progress = std::move(on_progress);
  state->on_done = std::move(on_done);
  render::ComputeJob job;
  job.slice = [state](render::ComputeContext& ctx) -> core::Result<bool> {
    auto r = stroke_slice(*state, ctx);
    if (!r) state->error = r.error();
    return r;
  };
  job.on_done = [state](core::Status status) {
    if (!state->on_done) return;
    if (status && state->outcome) {
      state->on_done(std::move(*state->outcome));
    } else {
      state->on_done(status ? core::make_error(core::ErrorCode::kInternal, "stroke ended without a result")
                            : status.error());
    }
    state->on_done = nullptr;
  };
  return job;
}

render::ComputeJob make_mask_command_job(MaskCommandSpec spec, SelectionDone on_done) {
  auto result = std::make_shared<std::optional<SelectionOutcome>>();
  render::ComputeJob job;
  job.slice = [spec = std::move(spec), result](render::ComputeContext& ctx) -> core::Result<bool> {
    auto r = resource(ctx);
    if (!r) return r.error();
    auto sel = channel_selection(**r, *spec.timepoint, spec.channel, spec.history);
    if (!sel) return sel.error();
    MaskVolume& mask = *(*sel)->mask;
    MaskHistory& history = (*sel)->history;
    switch (spec.command) {
      case MaskCommand::kUndo:
      case MaskCommand::kRedo: {
        auto restored = spec.command == MaskCommand::kUndo ? history.undo(mask.host()) : history.redo(mask.host());
        if (!restored) return restored.error();
        if (auto s = mask.upload(*restored); !s) return s.error();
        break;
      }
      case MaskCommand::kClear: {
        auto stats = compute_mask_stats(mask.host());
        if (stats && !stats->empty()) {
          if (auto s = history.record(mask.host()); !s) return s.error();
          if (auto s = mask.clear(); !s) return s.error();
        }
        break;
      }
      case MaskCommand::kRestore:
        if (!spec.restore) return invalid("no mask to restore");
        if (auto s = mask.upload(*spec.restore); !s) return s.error();
        break;
      case MaskCommand::kQuery: break;
    }
    const core::Volume& volume = *spec.timepoint->channels[static_cast<std::size_t>(spec.channel)];
    auto stats = compute_mask_stats(mask.host(), &volume);
    if (!stats) return stats.error();
    if (spec.command != MaskCommand::kQuery) publish(ctx, spec.channel, mask, *stats);
    *result = outcome_of(spec.channel, **sel, *stats);
    return true;
  };
  job.on_done = [result, on_done = std::move(on_done)](core::Status status) {
    if (!on_done) return;
    if (status && *result) {
      on_done(std::move(**result));
    } else {
      on_done(status ? core::make_error(core::ErrorCode::kInternal, "selection command ended without a result")
                     : status.error());
    }
  };
  return job;
}

}  // namespace fluocast::segment
