#include "label/live_job.hpp"

#include <algorithm>
#include <chrono>
#include <future>
#include <optional>
#include <string>
#include <utility>

#include <glm/common.hpp>

#include "label/label_textures.hpp"
#include "label/live_run.hpp"
#include "label/tiled_run.hpp"
#include "render/compute.hpp"
#include "render/host_label_ids.hpp"

namespace fluocast::label {

namespace {

constexpr const char* kLabelResource = "labels";
// Tile cores of at most 128³ (a 144³ box, 36 B a voxel with the cell measure: ~100 MiB of GPU
// memory) also where no GPU budget is set.
constexpr int kLargestTileCore = 128;

// The GL side of one label set, kept under the key until the next set replaces it or the key is
// forgotten (destroyed on the GL thread either way).
// A channel drawn in bricks (issue #9) keeps its shown IDs on the host (`host`, dense or only the
// bricks that hold labels): the renderer uploads them brick by brick into its budgeted cache, and
// `textures` holds only the colours.
struct LabelGpuResource final : render::GpuResource {
  LabelGpuResource(std::uint64_t id, int c, LabelTextures t, std::shared_ptr<const render::HostLabelIds> h)
      : set_id(id), channel(c), textures(std::move(t)), host(std::move(h)), bricked(host != nullptr) {}
  std::uint64_t set_id;
  int channel;
  LabelTextures textures;
  std::shared_ptr<const render::HostLabelIds> host;
  bool bricked;
};

// The host IDs the bricked renderer draws, sharing the label volume (no copy).
core::Result<std::shared_ptr<const render::HostLabelIds>> host_ids_of(std::shared_ptr<const LabelVolume> labels) {
  const glm::ivec3 dims = labels->dims;
  return render::HostLabelIds::dense(std::shared_ptr<const std::vector<std::uint32_t>>(labels, &labels->ids), dims);
}

// What a channel draws of one timepoint's IDs (exactly one of `dense` and `sparse`): on the whole
// path the IDs as a texture (sparse ones expanded for it); drawn in bricks, host IDs (dense ones
// shared, not copied) and the colours only.
struct ShownIds {
  LabelTextures textures;
  std::shared_ptr<const render::HostLabelIds> host;  // bricked only
};
core::Result<ShownIds> shown_ids(bool bricked, std::shared_ptr<const LabelVolume> dense,
                                 std::shared_ptr<const render::HostLabelIds> sparse, std::span<const Rgb8> lookup) {
  if (bricked) {
    std::shared_ptr<const render::HostLabelIds> host = std::move(sparse);
    if (!host) {
      auto ids = host_ids_of(std::move(dense));
      if (!ids) return ids.error();
      host = std::move(*ids);
    }
    auto textures = LabelTextures::upload_colors(host->dims(), lookup);
    if (!textures) return textures.error();
    return ShownIds{std::move(*textures), std::move(host)};
  }
  if (!dense) {
    auto expanded = std::make_shared<LabelVolume>(sparse->dims(), glm::dvec3(1.0));
    sparse->read_box({0, 0, 0}, expanded->dims, expanded->ids);
    dense = std::move(expanded);
  }
  auto textures = LabelTextures::upload(*dense, lookup);
  if (!textures) return textures.error();
  return ShownIds{std::move(*textures), nullptr};
}

// Publishes (or hides) the set's labels on its channel, keeping that channel's selection mask.
void publish(render::ComputeContext& ctx, const LabelGpuResource& r, const LabelDisplay& d) {
  render::ChannelOverlay overlay = ctx.overlay(r.channel);
  overlay.labels = d.show && !r.bricked ? r.textures.ids_texture() : 0;
  overlay.label_bricks = d.show ? r.host : nullptr;  // shared: the overlay keeps the IDs alive
  overlay.label_colors = d.show ? r.textures.colors_texture() : 0;
  overlay.highlighted_label = d.highlighted;
  overlay.label_mip_shaded = d.mip_shaded;
  ctx.set_overlay(r.channel, overlay);
}

// Uploads a one-timepoint label set (whole IDs or a streamed channel's label bricks) and shows it
// on its channel in place of the key's previous set.
core::Status show_label_set(render::ComputeContext& ctx, const LabelSetUpload& upload) {
  if (!upload.timepoint || (!upload.dense && !upload.sparse)) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "a label set needs its timepoint and IDs");
  }
  auto shown = shown_ids(ctx.bricked(*upload.timepoint), upload.dense, upload.sparse, upload.lookup);
  if (!shown) return shown.error();
  if (auto* old = dynamic_cast<LabelGpuResource*>(ctx.resource(kLabelResource)); old != nullptr) {
    publish(ctx, *old, LabelDisplay{old->set_id, false, 0, false});  // its textures die with the resource
  }
  auto resource =
      std::make_unique<LabelGpuResource>(upload.set_id, upload.channel, std::move(shown->textures), std::move(shown->host));
  publish(ctx, *resource, LabelDisplay{upload.set_id, true, 0, upload.mip_shaded});
  ctx.put_resource(kLabelResource, std::move(resource));
  return {};
}

// Brainbow tile by tile with the largest tile core whose box the GPU budget grants (reserved for
// the job: the caller releases it).
core::Result<std::unique_ptr<TiledBrainbowRun>> start_tiles(render::ComputeContext& ctx,
                                                            std::shared_ptr<const core::Volume> volume,
                                                            const BrainbowParams& params) {
  TiledBrainbowOptions options;
  core::Status granted = core::make_error(core::ErrorCode::kResourceExhausted, "no tile fits");
  for (int edge = kLargestTileCore; edge >= render::HostLabelIds::kBrickEdge; edge -= render::HostLabelIds::kBrickEdge) {
    const glm::ivec3 box = glm::min(glm::ivec3(edge + 2 * options.halo), volume->dims());
    granted = ctx.reserve_gpu_bytes(static_cast<std::size_t>(brainbow_gpu_bytes(box, params)));
    if (granted) {
      options.tile_core = edge;
      break;
    }
  }
  if (!granted) {
    return core::make_error(granted.error().code, "Synthetic Brainbow in tiles of 32³ voxels (plus a halo of " +
                                                      std::to_string(options.halo) + ") " + granted.error().message +
                                                      "; raise --gpu-budget-mb");
  }
  return TiledBrainbowRun::create(ctx.shaders(), std::move(volume), params, options);
}

// A label job's engines: whole label volumes (`run`) or Brainbow of a channel that cannot be
// labelled whole (`tiled`). They and the job's GPU reservation end with the job (done, failed or
// cancelled by flag).
struct LabelEngines {
  std::optional<LiveLabelRun> run;
  std::unique_ptr<TiledBrainbowRun> tiled;

  void end_when_over(render::ComputeContext& ctx, const core::Result<bool>& stepped) {
    if (stepped && !*stepped) return;
    run.reset();
    tiled.reset();
    (void)ctx.reserve_gpu_bytes(0);
  }
};

struct Work : LabelEngines {
  LiveJobRequest request;
  LiveJobCallbacks callbacks;
  std::optional<core::Error> too_large;  // tracking that does not fit, handed to on_too_large
  double reported_fraction = -1.0;

  core::Result<std::shared_ptr<const core::Timepoint>> timepoint_at(int t) const {
    if (request.loaded && request.loaded->index == t) return request.loaded;
    return request.dataset->timepoint(t);
  }

  core::Result<std::shared_ptr<const core::Volume>> volume_at(int t) const {
    auto loaded = timepoint_at(t);
    if (!loaded) return loaded.error();
    const std::shared_ptr<const core::Timepoint> tp = std::move(*loaded);
    const auto c = static_cast<std::size_t>(request.channel);
    if (c >= tp->channels.size() || !tp->channels[c]) {
      return core::make_error(core::ErrorCode::kCorruptData, "timepoint " + std::to_string(t) + " lacks the channel");
    }
    return tp->channels[c];
  }

  // The GPU engine holds whole label volumes: its memory is reserved in the GPU budget (a volume
  // drawn in bricks is usually too large for that and is refused clearly).
  core::Status reserve(render::ComputeContext& ctx, const core::Volume& volume) {
    const std::uint64_t bytes = brainbow_gpu_bytes(volume.dims(), request.params);
    if (auto s = ctx.reserve_gpu_bytes(static_cast<std::size_t>(bytes)); !s) {
      return core::make_error(s.error().code, std::string(request.tracking ? "tracking" : "Synthetic Brainbow") +
                                                  " keeps whole label volumes on the GPU and " + s.error().message +
                                                  "; label a cropped region or raise --gpu-budget-mb");
    }
    return {};
  }

  // Tracking also keeps every timepoint's labels on the host (to show any of them).
  core::Status fits(render::ComputeContext& ctx, const core::Volume& volume) {
    if (request.tracking) {
      if (auto s = check_live_tracking_bytes(volume.voxel_count(), request.first_timepoint, request.last_timepoint); !s) return s;
    }
    return reserve(ctx, volume);
  }

  core::Status start(render::ComputeContext& ctx) {
    const LiveJobRequest& r = request;
    if (!r.dataset) return core::make_error(core::ErrorCode::kInvalidArgument, "no dataset to label");
    auto volume = volume_at(r.first_timepoint);
    if (!volume) return volume.error();
    if (!r.tracking) {
      // Whole label volumes when they fit the budget (IDs equal to a whole-volume run), else tiles.
      if ((*volume)->is_streamed() || !reserve(ctx, **volume)) return start_tiled(ctx, *volume);
    } else if (auto s = fits(ctx, **volume); !s) {
      // Timepoints of a dataset share their size: the first tells whether the range fits.
      if (s.error().code == core::ErrorCode::kResourceExhausted && callbacks.on_too_large) {
        too_large = s.error();
        return {};
      }
      return s;
    }
    gpu::ShaderLibrary& shaders = ctx.shaders();
    core::Result<LiveLabelRun> created = core::make_error(core::ErrorCode::kInternal, "not started");
    if (r.tracking) {
      created = LiveLabelRun::tracking(shaders, [this](int t) { return volume_at(t); }, r.first_timepoint,
                                       r.last_timepoint, r.params, r.track);
    } else {
      created = LiveLabelRun::brainbow(shaders, *volume, r.first_timepoint, r.params);
    }
    if (!created) return created.error();
    run.emplace(std::move(*created));
    return {};
  }

  // A channel streamed from disk, or whose whole label volumes do not fit the GPU budget: Brainbow
  // tile by tile.
  core::Status start_tiled(render::ComputeContext& ctx, std::shared_ptr<const core::Volume> volume) {
    auto created = start_tiles(ctx, std::move(volume), request.params);
    if (!created) return created.error();
    tiled = std::move(*created);
    return {};
  }

  // A tile slice; when the last tile is stitched the set is shown (its label bricks on the host).
  core::Result<bool> step_tiled(render::ComputeContext& ctx) {
    auto progress = tiled->step(request.slice_budget_ms);
    if (!progress) return progress.error();
    if (!progress->finished) {
      // Slices that wait for a tile's read report nothing new (the session sends what changed).
      if (callbacks.on_progress && progress->fraction != reported_fraction) {
        reported_fraction = progress->fraction;
        callbacks.on_progress(LiveProgress{progress->fraction, request.first_timepoint, false});
      }
      return false;
    }
    auto done = tiled->finish();
    tiled.reset();
    if (!done) return done.error();
    (void)ctx.reserve_gpu_bytes(0);
    LiveLabelResult result;
    result.first_timepoint = result.last_timepoint = request.first_timepoint;
    result.in_tiles = true;
    result.components.push_back(std::move(done->table));
    result.colors = std::move(done->colors);
    result.lookup = std::move(done->lookup);
    result.sparse_labels = std::move(done->labels);
    auto timepoint = timepoint_at(request.first_timepoint);
    if (!timepoint) return timepoint.error();
    LabelSetUpload upload;
    upload.set_id = request.set_id;
    upload.channel = request.channel;
    upload.timepoint = std::move(*timepoint);
    upload.sparse = result.sparse_labels;
    upload.lookup = result.lookup;
    upload.mip_shaded = request.mip_shaded;
    if (auto s = show_label_set(ctx, upload); !s) return s.error();
    if (callbacks.on_finished) callbacks.on_finished(std::move(result), 0);
    return true;
  }

  core::Result<bool> slice(render::ComputeContext& ctx) {
    auto result = step(ctx);
    end_when_over(ctx, result);
    return result;
  }

  core::Result<bool> step(render::ComputeContext& ctx) {
    if (request.cancelled && request.cancelled->load()) {
      run.reset();
      tiled.reset();
      return true;
    }
    if (!run && !tiled) {
      if (auto s = start(ctx); !s) return s.error();
      if (too_large) {  // the caller tracks sparsely instead
        callbacks.on_too_large(*too_large);
        return true;
      }
    }
    if (tiled) return step_tiled(ctx);
    auto progress = run->step(request.slice_budget_ms);
    if (!progress) return progress.error();
    if (!progress->finished) {
      if (callbacks.on_progress) callbacks.on_progress(*progress);
      return false;
    }
    auto result = run->finish();
    run.reset();
    if (!result) return result.error();
    const std::size_t shown = static_cast<std::size_t>(
        std::clamp(request.shown_timepoint, result->first_timepoint, result->last_timepoint) - result->first_timepoint);
    // A channel drawn in bricks gets its IDs drawn from a host copy (the session keeps its own).
    auto shown_tp = timepoint_at(result->first_timepoint + static_cast<int>(shown));
    if (!shown_tp) return shown_tp.error();
    std::shared_ptr<const render::HostLabelIds> host;
    const bool bricked = ctx.bricked(**shown_tp);
    if (bricked) {
      auto ids = host_ids_of(std::make_shared<const LabelVolume>(result->labels[shown]));
      if (!ids) return ids.error();
      host = std::move(*ids);
    }
    auto textures = bricked ? LabelTextures::upload_colors(result->labels[shown], result->lookup)
                            : LabelTextures::upload(result->labels[shown], result->lookup);
    if (!textures) return textures.error();
    // The previous set's overlay goes first: its textures die with the replaced resource.
    if (auto* old = dynamic_cast<LabelGpuResource*>(ctx.resource(kLabelResource)); old != nullptr) {
      publish(ctx, *old, LabelDisplay{old->set_id, false, 0, false});
    }
    (void)ctx.reserve_gpu_bytes(0);  // the engine's volumes are gone; the display keeps no whole volume when bricked
    auto resource =
        std::make_unique<LabelGpuResource>(request.set_id, request.channel, std::move(*textures), std::move(host));
    publish(ctx, *resource, LabelDisplay{request.set_id, true, 0, request.mip_shaded});
    ctx.put_resource(kLabelResource, std::move(resource));
    if (callbacks.on_finished) callbacks.on_finished(std::move(*result), shown);
    return true;
  }
};

}  // namespace

render::ComputeJob make_live_label_job(LiveJobRequest request, LiveJobCallbacks callbacks) {
  auto work = std::make_shared<Work>();
  work->request = std::move(request);
  auto on_done = std::move(callbacks.on_done);
  work->callbacks = std::move(callbacks);
  render::ComputeJob job;
  job.slice = [work](render::ComputeContext& ctx) { return work->slice(ctx); };
  job.on_done = std::move(on_done);
  return job;
}

namespace {

core::Error cancelled_error() { return core::make_error(core::ErrorCode::kCancelled, "cancelled"); }

// One timepoint of sparse tracking. Its result is handed on exactly once: a job the renderer
// drops unrun (it stopped, or the key was forgotten) settles as cancelled when it is destroyed.
struct TimepointWork : LabelEngines {
  TimepointLabelRequest request;
  TimepointLabelCallbacks callbacks;
  double reported_fraction = -1.0;
  bool settled = false;

  ~TimepointWork() { settle(cancelled_error()); }

  void settle(core::Result<SparseLabels> labels) {
    if (settled) return;
    settled = true;
    if (callbacks.on_labelled) callbacks.on_labelled(std::move(labels));
  }

  void report(double fraction) {
    if (!callbacks.on_progress || fraction == reported_fraction) return;  // a slice waiting for a tile's read
    reported_fraction = fraction;
    callbacks.on_progress(fraction);
  }

  core::Status start(render::ComputeContext& ctx) {
    const std::shared_ptr<const core::Volume>& channel = request.channel;
    if (!channel) return core::make_error(core::ErrorCode::kInvalidArgument, "no channel to label");
    // Whole label volumes when they fit (IDs equal to RunBrainbow's whole run), else tiles.
    if (!channel->is_streamed() &&
        ctx.reserve_gpu_bytes(static_cast<std::size_t>(brainbow_gpu_bytes(channel->dims(), request.params)))) {
      auto created = LiveLabelRun::brainbow(ctx.shaders(), channel, 0, request.params);
      if (!created) return created.error();
      run.emplace(std::move(*created));
      return {};
    }
    auto created = start_tiles(ctx, channel, request.params);
    if (!created) return created.error();
    tiled = std::move(*created);
    return {};
  }

  core::Result<bool> step(render::ComputeContext& ctx) {
    if (request.cancelled && request.cancelled->load()) {
      settle(cancelled_error());
      return true;
    }
    if (!run && !tiled) {
      if (auto s = start(ctx); !s) return s.error();
    }
    // A slice of the engine (either kind reports the fraction of this timepoint).
    const auto stepped = [this](auto& engine) -> core::Result<bool> {
      auto progress = engine.step(request.slice_budget_ms);
      if (!progress) return progress.error();
      if (!progress->finished) report(progress->fraction);
      return progress->finished;
    };
    auto finished = tiled ? stepped(*tiled) : stepped(*run);
    if (!finished || !*finished) return finished;
    if (tiled) {
      auto done = tiled->finish();
      if (!done) {
        if (done.error().code != core::ErrorCode::kNotFound) return done.error();
        settle(no_labels(request.channel->dims(), TiledBrainbowOptions{}.max_label_bytes));  // no cell in this timepoint
        return true;
      }
      settle(sparse_labels_of(std::move(*done)));
      return true;
    }
    auto done = run->finish();
    if (!done) return done.error();
    // The IDs shared with the host form the tracker reads, not copied.
    auto labels = std::make_shared<const LabelVolume>(std::move(done->labels.front()));
    auto ids = host_ids_of(std::move(labels));
    if (!ids) return ids.error();
    settle(SparseLabels{std::move(*ids), std::move(done->components.front())});
    return true;
  }

  core::Result<bool> slice(render::ComputeContext& ctx) {
    auto result = step(ctx);
    end_when_over(ctx, result);
    if (!result) settle(result.error());
    return result;
  }
};

}  // namespace

render::ComputeJob make_timepoint_label_job(TimepointLabelRequest request, TimepointLabelCallbacks callbacks) {
  auto work = std::make_shared<TimepointWork>();
  work->request = std::move(request);
  work->callbacks = std::move(callbacks);
  render::ComputeJob job;
  job.slice = [work](render::ComputeContext& ctx) { return work->slice(ctx); };
  // A job refused at submission never runs a slice: its refusal is the labeller's answer.
  job.on_done = [work](core::Status status) {
    if (!status) work->settle(status.error());
  };
  return job;
}

SparseLabeller render_thread_labeller(ComputeSubmit submit, BrainbowParams params, double slice_budget_ms) {
  return [submit = std::move(submit), params = std::move(params), slice_budget_ms](
             const std::shared_ptr<const core::Volume>& channel,
             const std::function<bool(double)>& progress) -> core::Result<SparseLabels> {
    struct Waiting {
      std::promise<core::Result<SparseLabels>> promise;
      std::atomic<double> fraction{0.0};
    };
    auto waiting = std::make_shared<Waiting>();
    std::future<core::Result<SparseLabels>> labelled = waiting->promise.get_future();
    TimepointLabelRequest request;
    request.channel = channel;
    request.params = params;
    request.slice_budget_ms = slice_budget_ms;
    request.cancelled = std::make_shared<std::atomic<bool>>(false);
    const std::shared_ptr<std::atomic<bool>> cancelled = request.cancelled;
    TimepointLabelCallbacks callbacks;
    callbacks.on_progress = [waiting](double fraction) { waiting->fraction.store(fraction); };
    callbacks.on_labelled = [waiting](core::Result<SparseLabels> labels) { waiting->promise.set_value(std::move(labels)); };
    submit(make_timepoint_label_job(std::move(request), std::move(callbacks)));
    // Polled, not just awaited: progress, and the cancel it answers, is this thread's to call.
    while (labelled.wait_for(std::chrono::milliseconds(10)) != std::future_status::ready) {
      if (progress && !progress(waiting->fraction.load())) {
        cancelled->store(true);  // the job ends at its next slice; its result is dropped
        return cancelled_error();
      }
    }
    return labelled.get();
  };
}

render::ComputeJob make_label_set_job(LabelSetUpload upload, std::function<void(core::Status)> on_done) {
  render::ComputeJob job;
  job.slice = [upload = std::move(upload)](render::ComputeContext& ctx) -> core::Result<bool> {
    if (upload.cancelled && upload.cancelled->load()) return true;
    if (auto s = show_label_set(ctx, upload); !s) return s.error();
    return true;
  };
  job.on_done = std::move(on_done);
  return job;
}

render::ComputeJob make_label_display_job(LabelDisplay display, std::function<void(core::Status)> on_done) {
  render::ComputeJob job;
  job.slice = [display](render::ComputeContext& ctx) -> core::Result<bool> {
    auto* r = dynamic_cast<LabelGpuResource*>(ctx.resource(kLabelResource));
    if (r != nullptr && r->set_id == display.set_id) publish(ctx, *r, display);  // else superseded
    return true;
  };
  job.on_done = std::move(on_done);
  return job;
}

namespace {

// Shows another timepoint of the set (exactly one of `dense` and `sparse`; neither hides the set),
// drawn as the set's first timepoint was: host IDs for a bricked channel, else textures.
render::ComputeJob timepoint_job(LabelDisplay display, std::shared_ptr<const LabelVolume> dense,
                                 std::shared_ptr<const render::HostLabelIds> sparse, std::vector<Rgb8> lookup,
                                 std::function<void(core::Status)> on_done) {
  render::ComputeJob job;
  job.slice = [display, dense = std::move(dense), sparse = std::move(sparse), lookup = std::move(lookup)](
                  render::ComputeContext& ctx) -> core::Result<bool> {
    auto* r = dynamic_cast<LabelGpuResource*>(ctx.resource(kLabelResource));
    if (r == nullptr || r->set_id != display.set_id) return true;  // superseded
    if (!dense && !sparse) {
      publish(ctx, *r, LabelDisplay{display.set_id, false, 0, display.mip_shaded});
      return true;
    }
    auto shown = shown_ids(r->bricked, dense, sparse, lookup);  // the IDs are shared with the session
    if (!shown) return shown.error();
    // Unpublish first: the old textures die with the assignment below.
    publish(ctx, *r, LabelDisplay{display.set_id, false, 0, display.mip_shaded});
    if (r->bricked) r->host = std::move(shown->host);
    r->textures = std::move(shown->textures);
    publish(ctx, *r, display);
    return true;
  };
  job.on_done = std::move(on_done);
  return job;
}

}  // namespace

render::ComputeJob make_label_timepoint_job(LabelDisplay display, std::shared_ptr<const LabelVolume> labels,
                                            std::vector<Rgb8> lookup, std::function<void(core::Status)> on_done) {
  return timepoint_job(display, std::move(labels), nullptr, std::move(lookup), std::move(on_done));
}

render::ComputeJob make_sparse_label_timepoint_job(LabelDisplay display, std::shared_ptr<const render::HostLabelIds> labels,
                                                   std::vector<Rgb8> lookup, std::function<void(core::Status)> on_done) {
  return timepoint_job(display, nullptr, std::move(labels), std::move(lookup), std::move(on_done));
}

}  // namespace fluocast::label
