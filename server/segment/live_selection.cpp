#include "segment/live_selection.hpp"

#include "core/streamed_volume.hpp"
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "render/compute.hpp"
#include "segment/brick_list.hpp"
#include "segment/brush_engine.hpp"
#include "segment/gpu_volumes.hpp"
#include "segment/sparse_mask.hpp"
#include "segment/weight_map.hpp"
#include "segment/stroke_raster.hpp"
#include "segment/view_projection.hpp"

namespace fluocast::segment {

namespace {

constexpr std::string_view kResourceName = "segment.selection";

// One channel's selection: a whole-volume GPU mask, or for a channel drawn in bricks (issue #9)
// the host mask only, immutable once published; the renderer uploads its bricks with the
// channel's layout. Every change of a bricked selection makes a new volume, so frames, the
// session's copy and the undo snapshot never see one half-written.
//
// A streamed channel (larger than the host budget) has neither: its selection is a SparseMask
// (bricks where something is selected), published as a streamed u8 volume the renderer reads
// brick by brick; undo/redo keep earlier sparse versions, which share their untouched bricks.
struct ChannelSelection {
  std::optional<MaskVolume> mask;
  std::shared_ptr<const core::Volume> bricked;
  MaskHistory history;
  std::shared_ptr<const SparseMask> sparse;
  std::shared_ptr<const core::Volume> sparse_view;  // sparse_mask_volume(sparse)
  SparseMaskHistory sparse_history;
  const core::Volume& host() const { return bricked ? *bricked : mask->host(); }
  void set_sparse(std::shared_ptr<const SparseMask> next) {
    sparse = std::move(next);
    sparse_view = sparse_mask_volume(sparse);
  }
  std::size_t undo_steps() const { return sparse ? sparse_history.undo_steps() : history.undo_steps(); }
  std::size_t redo_steps() const { return sparse ? sparse_history.redo_steps() : history.redo_steps(); }
};

// A stroke on a bricked channel runs the engine over a working box: the bricks the stroke can
// reach plus one 8³ brick of margin per side (clamped to the volume), uploaded at full
// resolution as one texture. Diffusion thus crosses the render bricks' borders, and the margin
// holds every voxel the seed pass's gradients and the diffusion's neighbourhood read, so the
// result equals the stroke on the whole volume.
struct WorkingBox {
  glm::ivec3 region_lo{0};  // the listed bricks' box (dataset voxels): the only voxels that change
  glm::ivec3 region_size{0};
  glm::ivec3 box_lo{0};     // region + margin
  glm::ivec3 box_size{0};
};

// Lives on the render thread (destroyed there, with the context current).
struct SelectionResource final : render::GpuResource {
  std::unique_ptr<BrushEngine> engine;
  std::vector<ChannelSelection> channels;
  // The stroke in progress and the job it belongs to; a job that was cancelled leaves it behind,
  // and the next job drops it (jobs of one key run one at a time).
  std::optional<StrokeJob> stroke;
  std::uint64_t stroke_ticket = 0;  // of the job that owns `stroke`
  // Bricked strokes: the working box's mask the running StrokeJob writes, and where it lies.
  std::optional<MaskVolume> box_mask;
  WorkingBox box;
  // Streamed strokes: the box of the channel as read (the new mask bricks' intensity sums).
  std::optional<core::Volume> channel_box;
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

std::shared_ptr<core::Volume> host_copy(const core::Volume& v);

// The channel's mask, created empty (or re-created when the grid changed) on first use; kept as a
// GPU volume or as a bricked host mask as the channel is drawn (`bricked`), converted when that
// changes (the selection and its history survive).
core::Result<ChannelSelection*> channel_selection(SelectionResource& r, const core::Timepoint& tp, int channel,
                                                  const MaskHistoryLimits& limits, bool bricked) {
  if (channel < 0 || static_cast<std::size_t>(channel) >= tp.channels.size()) return invalid("no such channel");
  if (r.channels.size() < tp.channels.size()) r.channels.resize(tp.channels.size());
  ChannelSelection& sel = r.channels[static_cast<std::size_t>(channel)];
  const core::Volume& volume = *tp.channels[static_cast<std::size_t>(channel)];
  const VolumeFrame frame = frame_of(volume);
  const auto fits = [&](glm::ivec3 dims, glm::dvec3 spacing) { return dims == frame.dims && spacing == frame.spacing_um; };
  const bool have_whole = sel.mask && fits(sel.mask->frame().dims, sel.mask->frame().spacing_um);
  const bool have_bricked = sel.bricked && fits(sel.bricked->dims(), sel.bricked->spacing_um());
  const bool have_sparse = sel.sparse && fits(sel.sparse->dims(), sel.sparse->spacing_um());
  if (volume.is_streamed()) {
    // A dense mask of an earlier in-memory timepoint becomes sparse (its history does not follow).
    if (!have_sparse) {
      std::shared_ptr<const SparseMask> next = std::make_shared<SparseMask>(frame.dims, frame.spacing_um);
      if (have_whole || have_bricked) {
        auto converted = sparse_from_dense(have_bricked ? *sel.bricked : sel.mask->host(), volume);
        if (!converted) return converted.error();
        next = std::move(*converted);
      }
      sel.set_sparse(std::move(next));
      sel.sparse_history = SparseMaskHistory(limits.max_steps);
    }
    sel.mask.reset();
    sel.bricked.reset();
    return &sel;
  }
  if (have_sparse) {  // the channel is in memory again: the selection becomes dense
    sel.bricked = std::make_shared<const core::Volume>(dense_of(*sel.sparse));
    sel.history = MaskHistory(limits);
    sel.mask.reset();
    sel.sparse.reset();
    sel.sparse_view.reset();
    return channel_selection(r, tp, channel, limits, bricked);
  }
  sel.sparse.reset();
  sel.sparse_view.reset();
  if (bricked) {
    if (have_whole) {
      sel.bricked = host_copy(sel.mask->host());
    } else if (!have_bricked) {
      sel.bricked = std::make_shared<const core::Volume>(frame.dims, core::DataType::kU8, frame.spacing_um);
      sel.history = MaskHistory(limits);
    }
    sel.mask.reset();
    return &sel;
  }
  if (!have_whole) {
    auto mask = MaskVolume::create(frame);
    if (!mask) return mask.error();
    if (have_bricked) {
      if (auto s = mask->upload(*sel.bricked); !s) return s.error();
    } else {
      sel.history = MaskHistory(limits);
    }
    sel.mask = std::move(*mask);
  }
  sel.bricked.reset();
  return &sel;
}

std::shared_ptr<core::Volume> host_copy(const core::Volume& v) {
  auto copy = std::make_shared<core::Volume>(v.dims(), v.type(), v.spacing_um());
  std::copy(v.bytes().begin(), v.bytes().end(), copy->bytes().begin());
  return copy;
}

void publish(render::ComputeContext& ctx, int channel, const ChannelSelection& sel, const MaskStats& stats) {
  // Only the selection fields: what other jobs (labels) draw over the channel stays.
  render::ChannelOverlay overlay = ctx.overlay(channel);
  // An empty selection draws nothing: frames go back to the plain ray caster.
  overlay.selection_mask = stats.empty() || !sel.mask ? 0 : sel.mask->texture_id();
  overlay.selection_bricks = stats.empty() ? nullptr : sel.sparse ? sel.sparse_view : sel.bricked;
  ctx.set_overlay(channel, overlay);
}

SelectionOutcome outcome_of(int channel, const ChannelSelection& sel, const MaskStats& stats) {
  SelectionOutcome out;
  out.channel = channel;
  out.stats = stats;
  out.undo_steps = sel.undo_steps();
  out.redo_steps = sel.redo_steps();
  // Bricked and sparse masks are immutable: shared, not copied.
  out.mask = sel.sparse ? sel.sparse_view : sel.bricked ? sel.bricked : host_copy(sel.mask->host());
  return out;
}

// Drops a stroke left by a cancelled or failed job, with its working box and reservation.
void drop_stroke(SelectionResource& res, render::ComputeContext& ctx) {
  if (res.stroke) res.stroke->cancel();
  res.stroke.reset();
  res.channel_box.reset();
  if (res.box_mask) {
    res.box_mask.reset();
    res.engine->release_scratch();
    (void)ctx.reserve_gpu_bytes(0);
  }
}

// A copy of the box [lo, lo + size) of `v` (same type and spacing).
core::Volume copy_box(const core::Volume& v, glm::ivec3 lo, glm::ivec3 size) {
  core::Volume out(size, v.type(), v.spacing_um());
  const std::size_t bpv = core::bytes_per_voxel(v.type());
  const std::size_t row = static_cast<std::size_t>(size.x) * bpv;
  const auto src = v.bytes();
  auto dst = out.bytes();
  std::size_t at = 0;
  for (int z = 0; z < size.z; ++z)
    for (int y = 0; y < size.y; ++y, at += row) {
      std::copy_n(src.begin() + static_cast<std::ptrdiff_t>(v.index(lo.x, lo.y + y, lo.z + z) * bpv), row,
                  dst.begin() + static_cast<std::ptrdiff_t>(at));
    }
  return out;
}

// Writes the box [from_lo, from_lo + size) of `from` into `to` at `to_lo` (both u8).
void paste_box(const core::Volume& from, glm::ivec3 from_lo, core::Volume& to, glm::ivec3 to_lo, glm::ivec3 size) {
  const auto src = from.bytes();
  auto dst = to.bytes();
  for (int z = 0; z < size.z; ++z)
    for (int y = 0; y < size.y; ++y) {
      std::copy_n(src.begin() + static_cast<std::ptrdiff_t>(from.index(from_lo.x, from_lo.y + y, from_lo.z + z)),
                  size.x, dst.begin() + static_cast<std::ptrdiff_t>(to.index(to_lo.x, to_lo.y + y, to_lo.z + z)));
    }
}

std::string box_text(glm::ivec3 s) {
  return std::to_string(s.x) + "x" + std::to_string(s.y) + "x" + std::to_string(s.z);
}

std::string mib_text(std::size_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
  return text;
}

// The box [lo, lo + size) of `v` (in memory or streamed: read through its source), keeping the
// channel's range so intensities normalize as on the whole channel.
core::Result<core::Volume> read_volume_box(const core::Volume& v, glm::ivec3 lo, glm::ivec3 size) {
  core::Volume out(size, v.type(), v.spacing_um());
  if (auto s = v.read_box(lo, size, out.bytes()); !s) return s.error();
  out.set_significant_bits(v.significant_bits());
  out.set_range(v.min_value(), v.max_value());
  return out;
}

// A working box of a streamed channel read off the render thread (issue #9): the read is a file
// read of the whole box, and frames keep being drawn while it runs. One reader thread per stroke
// (a key's jobs run one at a time); it holds what it reads, so a cancelled job just drops it.
struct BoxRead {
  glm::ivec3 lo{0};
  glm::ivec3 size{0};
  std::atomic<bool> ready{false};
  std::optional<core::Result<core::Volume>> box;  // set before `ready`
};

// Null when no thread could be started (the caller reads on this thread instead).
std::shared_ptr<BoxRead> start_box_read(std::shared_ptr<const core::Volume> channel, glm::ivec3 lo, glm::ivec3 size) {
  auto read = std::make_shared<BoxRead>();
  read->lo = lo;
  read->size = size;
  try {
    std::thread([read, channel = std::move(channel)] {
      read->box.emplace(read_volume_box(*channel, read->lo, read->size));
      read->ready.store(true, std::memory_order_release);
    }).detach();
  } catch (const std::system_error&) {
    return nullptr;
  }
  return read;
}

// The working box of a stroke on a bricked channel: the bricks the stroke can reach plus a margin
// (nullopt: it reaches none). A streamed channel's box over the host bound is refused here, before
// anything is read. Plain CPU work, the same on every call for the same stroke.
core::Result<std::optional<WorkingBox>> plan_working_box(const ChannelSelection& sel, const core::Volume& volume,
                                                         const StrokeSpec& spec) {
  const VolumeFrame frame = frame_of(volume);
  auto raster = rasterize_stroke(spec.request);  // validates the request
  if (!raster) return raster.error();
  const ViewProjection view(spec.request.camera, spec.request.viewport);
  const auto bricks = bricks_under_stroke(frame, view, *raster, spec.request.clip_planes);
  if (bricks.empty()) return std::optional<WorkingBox>();
  glm::ivec3 lo = bricks.front();
  glm::ivec3 hi = bricks.front();
  for (const auto& b : bricks) {
    lo = glm::min(lo, b);
    hi = glm::max(hi, b);
  }
  WorkingBox box;
  const bool sparse = sel.sparse != nullptr;
  if (sparse) {
    // A sparse mask takes whole bricks of its own grid: the region grows to that grid (voxels
    // the engine does not reach keep their value, or are cleared by a replacing stroke anyway).
    hi = glm::min((hi + kBrickSize + (kSparseBrick - 1)) / kSparseBrick * kSparseBrick, frame.dims) - kBrickSize;
    lo = lo / kSparseBrick * kSparseBrick;
  }
  box.region_lo = lo;
  box.region_size = glm::min(hi + kBrickSize, frame.dims) - lo;
  // One brick of margin keeps the box on the 8³ grid the engine's passes use.
  box.box_lo = glm::max(lo - kBrickSize, glm::ivec3(0));
  box.box_size = glm::min(hi + 2 * kBrickSize, frame.dims) - box.box_lo;
  const std::size_t voxels =
      static_cast<std::size_t>(box.box_size.x) * static_cast<std::size_t>(box.box_size.y) * static_cast<std::size_t>(box.box_size.z);
  if (sparse) {
    // The box is read from disk into host memory (channel, mask box, engine's host mirror).
    const std::size_t host_bytes = voxels * (core::bytes_per_voxel(volume.type()) + 2);
    if (host_bytes > spec.streamed.max_box_bytes) {
      return core::make_error(core::ErrorCode::kResourceExhausted,
                              "the stroke's working box of " + box_text(box.box_size) + " voxels needs " +
                                  mib_text(host_bytes) + " of host memory, more than the " +
                                  mib_text(spec.streamed.max_box_bytes) +
                                  " a stroke on a channel streamed from disk may read; paint a smaller region");
    }
  }
  return std::optional<WorkingBox>(box);
}

// Starts a stroke on a bricked channel: plans the working box, reserves it in the GPU budget,
// uploads the box of the channel (`read`: as read off the render thread, when it was) and of the
// mask. `res.stroke` is left unset when the stroke reaches no brick (the caller finishes at once).
core::Status begin_bricked_stroke(SelectionResource& res, ChannelSelection& sel, render::ComputeContext& ctx,
                                  const core::Volume& volume, const StrokeSpec& spec, BoxRead* read = nullptr) {
  const VolumeFrame frame = frame_of(volume);
  res.box = WorkingBox{};
  auto planned = plan_working_box(sel, volume, spec);
  if (!planned) return planned.error();
  if (!*planned) return {};
  const WorkingBox box = **planned;
  const bool sparse = sel.sparse != nullptr;
  const std::size_t voxels =
      static_cast<std::size_t>(box.box_size.x) * static_cast<std::size_t>(box.box_size.y) * static_cast<std::size_t>(box.box_size.z);
  const std::size_t bytes =
      voxels * (core::bytes_per_voxel(volume.type()) + 1 /* box mask */ + BrushEngine::scratch_bytes_per_voxel());
  if (auto s = ctx.reserve_gpu_bytes(bytes); !s) {
    return core::make_error(s.error().code, "the stroke's working box of " + box_text(box.box_size) + " voxels " +
                                                s.error().message + "; paint a smaller region or raise --gpu-budget-mb");
  }
  VolumeFrame box_frame{box.box_size, frame.spacing_um, box.box_lo, frame.dims};
  // Only the box's voxels are read (through the source when the channel is streamed).
  const bool read_ahead = read != nullptr && read->box && read->lo == box.box_lo && read->size == box.box_size;
  auto channel_box = read_ahead ? std::move(*read->box) : read_volume_box(volume, box.box_lo, box.box_size);
  if (!channel_box) {
    (void)ctx.reserve_gpu_bytes(0);
    return channel_box.error();
  }
  auto channel = ChannelTexture::upload(*channel_box, box_frame, volume.intensity_scale());
  if (!channel) {
    (void)ctx.reserve_gpu_bytes(0);
    return channel.error();
  }
  auto mask = MaskVolume::create(box_frame);
  if (!mask) {
    (void)ctx.reserve_gpu_bytes(0);
    return mask.error();
  }
  // Select starts from nothing; the others grow, or subtract from, the mask as it is.
  if (spec.request.type != BrushType::kSelect) {
    auto mask_box = sparse ? read_volume_box(*sel.sparse_view, box.box_lo, box.box_size)
                           : core::Result<core::Volume>(copy_box(sel.host(), box.box_lo, box.box_size));
    if (!mask_box) {
      (void)ctx.reserve_gpu_bytes(0);
      return mask_box.error();
    }
    mask_box->set_spacing_um(frame.spacing_um);
    if (auto s = mask->upload(*mask_box); !s) {
      (void)ctx.reserve_gpu_bytes(0);
      return s.error();
    }
  }
  res.box_mask = std::move(*mask);
  // The channel box is read by the seed pass only, which runs inside begin_stroke.
  auto job = res.engine->begin_stroke(*res.box_mask, *channel, spec.tf, spec.request);
  if (!job) {
    res.box_mask.reset();
    res.engine->release_scratch();
    (void)ctx.reserve_gpu_bytes(0);
    return job.error();
  }
  res.stroke = std::move(*job);
  res.box = box;
  if (sparse) res.channel_box = std::move(*channel_box);
  return {};
}

struct BrickedFinish {
  MaskStats stats;
  std::size_t changed_voxels = 0;
  int iterations = 0;
  bool converged = false;
};

// Ends the engine's stroke of a bricked or sparse selection, with its iteration counts in `out`;
// on failure the stroke is dropped.
core::Status end_engine_stroke(SelectionResource& res, render::ComputeContext& ctx, BrickedFinish& out) {
  auto result = res.stroke->finish(nullptr);
  res.stroke.reset();
  if (!result) {
    drop_stroke(res, ctx);
    return result.error();
  }
  out.iterations = result->iterations;
  out.converged = result->converged;
  return {};
}

// Ends a stroke on a streamed channel: the region's sparse bricks are rebuilt from the box mask
// (with their sums from the channel box) into a new version sharing the other bricks. A version
// over the bound is refused and the selection stays as it was.
core::Result<BrickedFinish> finish_sparse_stroke(SelectionResource& res, ChannelSelection& sel,
                                                 render::ComputeContext& ctx, BrushType type,
                                                 const StreamedSelectionLimits& limits) {
  BrickedFinish out;
  const std::shared_ptr<const SparseMask> before = sel.sparse;
  const bool replace = type == BrushType::kSelect;
  std::shared_ptr<const SparseMask> next = replace ? before->cleared() : before;
  if (res.stroke) {
    if (auto ended = end_engine_stroke(res, ctx, out); !ended) return ended.error();
    const WorkingBox& b = res.box;
    auto rebuilt = before->with_region(res.box_mask->host(), res.channel_box ? &*res.channel_box : nullptr, b.box_lo,
                                       b.region_lo, b.region_size, replace);
    if (!rebuilt) {
      drop_stroke(res, ctx);
      return rebuilt.error();
    }
    next = std::move(*rebuilt);
  }
  drop_stroke(res, ctx);
  out.changed_voxels = before->count_changed(*next);
  if (out.changed_voxels == 0) {
    out.stats = before->stats();
    return out;
  }
  if (next->bytes() > limits.max_mask_bytes) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "this selection would hold " + mib_text(next->bytes()) + " of mask bricks, more than the " +
                                mib_text(limits.max_mask_bytes) +
                                " a selection of a channel streamed from disk may hold; the selection is unchanged "
                                "(paint a smaller region or erase part of it)");
  }
  out.stats = next->stats();
  sel.sparse_history.record(before);
  sel.set_sparse(std::move(next));
  sel.sparse_history.trim(*sel.sparse, limits.max_mask_bytes);
  return out;
}

// Ends a bricked stroke: the region of the box mask goes into a new host mask (a replacing
// stroke clears the rest), which is published; the box and its reservation are released.
core::Result<BrickedFinish> finish_bricked_stroke(SelectionResource& res, ChannelSelection& sel,
                                                  render::ComputeContext& ctx, const core::Volume& volume,
                                                  BrushType type, const StreamedSelectionLimits& limits) {
  if (sel.sparse) return finish_sparse_stroke(res, sel, ctx, type, limits);
  BrickedFinish out;
  const std::shared_ptr<const core::Volume> before = sel.bricked;
  std::shared_ptr<core::Volume> next;
  const bool replace = type == BrushType::kSelect;
  if (replace) {
    next = std::make_shared<core::Volume>(before->dims(), core::DataType::kU8, before->spacing_um());
  } else {
    next = host_copy(*before);
  }
  if (res.stroke) {
    if (auto ended = end_engine_stroke(res, ctx, out); !ended) return ended.error();
    const WorkingBox& b = res.box;
    paste_box(res.box_mask->host(), b.region_lo - b.box_lo, *next, b.region_lo, b.region_size);
  }
  drop_stroke(res, ctx);
  auto changed = count_changed_voxels(*before, *next);
  if (!changed) return changed.error();
  out.changed_voxels = *changed;
  auto stats = compute_mask_stats(*next, &volume);
  if (!stats) return stats.error();
  out.stats = *stats;
  if (out.changed_voxels > 0) {
    if (auto s = sel.history.record(*before); !s) return s.error();
    sel.bricked = std::move(next);
  }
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
  std::shared_ptr<BoxRead> box_read;  // a streamed channel's working box being read off the render thread
};

// The stroke on a bricked channel: the engine runs over the working box (see WorkingBox).
core::Result<bool> bricked_stroke_slice(StrokeState& st, SelectionResource& res, ChannelSelection& sel,
                                        render::ComputeContext& ctx) {
  const auto& channel_ptr = st.spec.timepoint->channels[static_cast<std::size_t>(st.spec.channel)];
  const core::Volume& volume = *channel_ptr;
  if (!st.started && st.box_read) {
    // The box is being read: this slice draws nothing, so frames go on meanwhile.
    if (!st.box_read->ready.load(std::memory_order_acquire)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      return false;
    }
  } else if (!st.started) {
    drop_stroke(res, ctx);  // left by a cancelled job
    // The tone-mapping weight map (SPEC §6): render_view_image draws bricked volumes in bricks,
    // before the working box is reserved. A tone the bricked path cannot draw (equalization)
    // leaves the stroke without a map rather than failing it.
    StrokeRequest& request = st.spec.request;
    if (st.spec.weight_scene && !request.weight_map && tone_mapping_active(*st.spec.weight_scene, st.spec.channel)) {
      auto map = render_weight_map(ctx, st.spec.timepoint, *st.spec.weight_scene, st.spec.channel, request.camera,
                                   request.viewport);
      if (map) {
        request.weight_map = std::move(*map);
      } else if (map.error().code != core::ErrorCode::kUnsupported) {
        return map.error();
      }
    }
    // A streamed channel's working box is a file read: it starts on a reader thread, and the
    // stroke begins in the slice that finds it read.
    if (sel.sparse != nullptr) {
      auto planned = plan_working_box(sel, volume, st.spec);
      if (!planned) return planned.error();
      if (*planned) {
        st.box_read = start_box_read(channel_ptr, (*planned)->box_lo, (*planned)->box_size);
        if (st.box_read) return false;
      }
    }
  }
  if (!st.started) {
    if (auto s = begin_bricked_stroke(res, sel, ctx, volume, st.spec, st.box_read.get()); !s) return s.error();
    st.box_read.reset();
    st.ticket = ++res.stroke_ticket;
    st.started = true;
    if (!res.stroke) {  // the stroke reaches no brick: finish at once
      auto done = finish_bricked_stroke(res, sel, ctx, volume, st.spec.request.type, st.spec.streamed);
      if (!done) return done.error();
      publish(ctx, st.spec.channel, sel, done->stats);
      SelectionOutcome out = outcome_of(st.spec.channel, sel, done->stats);
      out.changed_voxels = done->changed_voxels;
      st.outcome = std::move(out);
      return true;
    }
  }
  if (!res.stroke || res.stroke_ticket != st.ticket) return core::make_error(core::ErrorCode::kCancelled, "stroke was dropped");
  auto progress = res.stroke->run(std::max(1, st.spec.iterations_per_slice));
  if (!progress) {
    drop_stroke(res, ctx);
    return progress.error();
  }
  if (st.on_progress) st.on_progress(SelectionProgress{progress->iterations_done, progress->iterations_total});
  if (!progress->done) return false;
  auto done = finish_bricked_stroke(res, sel, ctx, volume, st.spec.request.type, st.spec.streamed);
  if (!done) return done.error();
  publish(ctx, st.spec.channel, sel, done->stats);
  SelectionOutcome out = outcome_of(st.spec.channel, sel, done->stats);
  out.iterations = done->iterations;
  out.converged = done->converged;
  out.changed_voxels = done->changed_voxels;
  st.outcome = std::move(out);
  return true;
}

core::Result<bool> stroke_slice(StrokeState& st, render::ComputeContext& ctx) {
  auto r = resource(ctx);
  if (!r) return r.error();
  SelectionResource& res = **r;
  const core::Timepoint& tp = *st.spec.timepoint;
  if (st.spec.channel < 0 || static_cast<std::size_t>(st.spec.channel) >= tp.channels.size()) {
    return invalid("no such channel");
  }
  const bool bricked = ctx.bricked(tp);
  auto sel = channel_selection(res, tp, st.spec.channel, st.spec.history, bricked);
  if (!sel) return sel.error();
  if (bricked) return bricked_stroke_slice(st, res, **sel, ctx);
  if (!st.started) {
    drop_stroke(res, ctx);  // left by a cancelled job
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
  publish(ctx, st.spec.channel, **sel, result->stats);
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

namespace {

// Undo, redo, clear and restore on a streamed channel's sparse selection.
core::Status sparse_mask_command(ChannelSelection& sel, const MaskCommandSpec& spec, const core::Volume& volume) {
  switch (spec.command) {
    case MaskCommand::kUndo:
    case MaskCommand::kRedo: {
      auto restored = spec.command == MaskCommand::kUndo ? sel.sparse_history.undo(sel.sparse)
                                                         : sel.sparse_history.redo(sel.sparse);
      if (!restored) return restored.error();
      sel.set_sparse(std::move(*restored));
      break;
    }
    case MaskCommand::kClear:
      if (sel.sparse->allocated_bricks() > 0) {
        sel.sparse_history.record(sel.sparse);
        sel.set_sparse(sel.sparse->cleared());
      }
      break;
    case MaskCommand::kRestore: {
      if (!spec.restore) return invalid("no mask to restore");
      if (spec.restore->type() != core::DataType::kU8 || spec.restore->dims() != volume.dims()) {
        return invalid("mask must be u8 with the channel's dimensions");
      }
      std::shared_ptr<const SparseMask> next;
      if (sparse_mask_of(*spec.restore) != nullptr) {
        next = std::dynamic_pointer_cast<const SparseMask>(spec.restore->source());
        // The channel's voxel size, as the dense restore does (the stored one may be older).
        if (next->spacing_um() != volume.spacing_um()) next = next->with_spacing(volume.spacing_um());
      } else if (!spec.restore->is_streamed()) {
        auto converted = sparse_from_dense(*spec.restore, volume);
        if (!converted) return converted.error();
        next = std::move(*converted);
      } else {
        return invalid("the mask to restore cannot be read");
      }
      if (next->bytes() > spec.streamed.max_mask_bytes) {
        return core::make_error(core::ErrorCode::kResourceExhausted,
                                "the stored selection holds " + mib_text(next->bytes()) + " of mask bricks, more than the " +
                                    mib_text(spec.streamed.max_mask_bytes) +
                                    " a selection of a channel streamed from disk may hold");
      }
      sel.set_sparse(std::move(next));
      break;
    }
    case MaskCommand::kQuery: break;
  }
  sel.sparse_history.trim(*sel.sparse, spec.streamed.max_mask_bytes);
  return {};
}

// Undo, redo, clear and restore on a bricked selection: each makes a new host mask.
core::Status bricked_mask_command(ChannelSelection& sel, const MaskCommandSpec& spec) {
  const core::Volume& current = *sel.bricked;
  switch (spec.command) {
    case MaskCommand::kUndo:
    case MaskCommand::kRedo: {
      auto restored = spec.command == MaskCommand::kUndo ? sel.history.undo(current) : sel.history.redo(current);
      if (!restored) return restored.error();
      restored->set_spacing_um(current.spacing_um());
      sel.bricked = std::make_shared<const core::Volume>(std::move(*restored));
      break;
    }
    case MaskCommand::kClear: {
      auto stats = compute_mask_stats(current);
      if (stats && !stats->empty()) {
        if (auto s = sel.history.record(current); !s) return s;
        sel.bricked = std::make_shared<const core::Volume>(current.dims(), core::DataType::kU8, current.spacing_um());
      }
      break;
    }
    case MaskCommand::kRestore: {
      if (!spec.restore) return invalid("no mask to restore");
      if (spec.restore->type() != core::DataType::kU8 || spec.restore->dims() != current.dims()) {
        return invalid("mask must be u8 with the channel's dimensions");
      }
      auto copy = host_copy(*spec.restore);
      copy->set_spacing_um(current.spacing_um());
      sel.bricked = std::move(copy);
      break;
    }
    case MaskCommand::kQuery: break;
  }
  return {};
}

}  // namespace

render::ComputeJob make_mask_command_job(MaskCommandSpec spec, SelectionDone on_done) {
  auto result = std::make_shared<std::optional<SelectionOutcome>>();
  render::ComputeJob job;
  job.slice = [spec = std::move(spec), result](render::ComputeContext& ctx) mutable -> core::Result<bool> {
    auto r = resource(ctx);
    if (!r) return r.error();
    if (spec.channel < 0 || static_cast<std::size_t>(spec.channel) >= spec.timepoint->channels.size()) {
      return invalid("no such channel");
    }
    const bool bricked = ctx.bricked(*spec.timepoint);
    auto sel = channel_selection(**r, *spec.timepoint, spec.channel, spec.history, bricked);
    if (!sel) return sel.error();
    // A stored sparse selection (the channel was streamed when it was saved) on a channel now in
    // memory: its dense form.
    if (spec.restore && !(*sel)->sparse) {
      if (const SparseMask* stored = sparse_mask_of(*spec.restore)) {
        spec.restore = std::make_shared<const core::Volume>(dense_of(*stored));
      }
    }
    if ((*sel)->sparse) {
      const core::Volume& volume = *spec.timepoint->channels[static_cast<std::size_t>(spec.channel)];
      if (auto done = sparse_mask_command(**sel, spec, volume); !done) return done.error();
      const MaskStats stats = (*sel)->sparse->stats();
      if (spec.command != MaskCommand::kQuery) publish(ctx, spec.channel, **sel, stats);
      *result = outcome_of(spec.channel, **sel, stats);
      return true;
    }
    if (bricked) {
      auto done = bricked_mask_command(**sel, spec);
      if (!done) return done.error();
      const core::Volume& volume = *spec.timepoint->channels[static_cast<std::size_t>(spec.channel)];
      auto stats = compute_mask_stats((*sel)->host(), &volume);
      if (!stats) return stats.error();
      if (spec.command != MaskCommand::kQuery) publish(ctx, spec.channel, **sel, *stats);
      *result = outcome_of(spec.channel, **sel, *stats);
      return true;
    }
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
    if (spec.command != MaskCommand::kQuery) publish(ctx, spec.channel, **sel, *stats);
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
