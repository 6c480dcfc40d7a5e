// Issue #8 in the live service: RunBrainbow / RunTracking as compute jobs on the render thread
// (label::LiveLabelRun, a bounded slice between frames), JobProgress while they run, CancelJob,
// and the finished label set: LabelState + paged ComponentList + Tracks to every client,
// highlight and display settings (drawn by the ray caster's LABELS variant), CSV downloads.
#include <algorithm>
#include <chrono>
#include <utility>

#include <boost/asio/post.hpp>

#include "label/live_job.hpp"
#include "label/selection_components.hpp"
#include "label/sparse_tracking.hpp"
#include "session/label_codec.hpp"
#include "session/log.hpp"
#include "session/session.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;
namespace asio = boost::asio;

namespace {

constexpr double kSliceBudgetMs = 12.0;  // GPU time per slice between frames
constexpr auto kProgressInterval = std::chrono::milliseconds(150);
std::atomic<std::uint64_t> next_label_set_id{1};

core::Error invalid(std::string message) {
  return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message));
}

// A components result as a one-timepoint label set (dense IDs, or a streamed channel's sparse ones).
label::LiveLabelResult components_result(label::SelectionComponents computed, label::ComponentsOf kind, int timepoint,
                                         bool six_connected) {
  label::LiveLabelResult out;
  out.first_timepoint = out.last_timepoint = timepoint;
  out.components_of = kind;
  out.six_connected = six_connected;
  out.components.push_back(std::move(computed.table));
  out.colors = std::move(computed.colors);
  out.lookup = std::move(computed.lookup);
  if (computed.dense) out.labels.push_back(std::move(*std::const_pointer_cast<label::LabelVolume>(computed.dense)));
  out.sparse_labels = std::move(computed.sparse);
  return out;
}

// Tracking that cannot hold whole label volumes (a channel streamed from disk, or over the GPU
// budget or the live bound), off the strand: each timepoint labelled by Synthetic Brainbow in a
// render-thread job (`labeller`: whole or tile by tile, as RunBrainbow), tracked brick by brick
// here (issue #9 p5).
std::function<core::Result<label::LiveLabelResult>(const std::function<bool(double)>&)> sparse_tracking_compute(
    std::shared_ptr<core::Dataset> dataset, std::shared_ptr<const core::Timepoint> loaded, std::size_t channel, int first,
    int last, label::SparseLabeller labeller, std::uint32_t seed, label::TrackParams track) {
  return [dataset = std::move(dataset), loaded = std::move(loaded), channel, first, last, track,
          labeller = std::move(labeller), seed](const std::function<bool(double)>& progress)
             -> core::Result<label::LiveLabelResult> {
    const label::ChannelAt channel_at = [&dataset, &loaded, channel](int t) -> core::Result<std::shared_ptr<const core::Volume>> {
      auto timepoint = loaded && loaded->index == t ? core::Result<std::shared_ptr<const core::Timepoint>>(loaded) : dataset->timepoint(t);
      if (!timepoint) return timepoint.error();
      if (channel >= (*timepoint)->channels.size() || !(*timepoint)->channels[channel]) {
        return core::make_error(core::ErrorCode::kCorruptData, "timepoint " + std::to_string(t) + " lacks the channel");
      }
      return (*timepoint)->channels[channel];
    };
    label::SparseTrackingOptions options;
    options.track = track;
    options.progress = [&progress](int, double fraction) { return progress(fraction); };
    auto tracked = label::track_sparse(channel_at, first, last, labeller, options);
    if (!tracked) return tracked.error();
    return label::live_sparse_tracking(std::move(*tracked), seed);
  };
}

}  // namespace

void Session::handle_label_message(ClientState& client, std::uint64_t seq, const v1::ClientMessage& message) {
  switch (message.msg_case()) {
    case v1::ClientMessage::kRunBrainbow: return run_label_job(client, seq, &message.run_brainbow(), nullptr);
    case v1::ClientMessage::kRunTracking: return run_label_job(client, seq, nullptr, &message.run_tracking());
    case v1::ClientMessage::kHighlightComponent: return highlight_component(client, seq, message.highlight_component());
    case v1::ClientMessage::kSetLabelDisplay: return set_label_display(client, seq, message.set_label_display());
    case v1::ClientMessage::kRequestComponents: return send_component_page(client, seq, message.request_components());
    case v1::ClientMessage::kRequestLabelCsv: return send_label_csv(client, seq, message.request_label_csv());
    case v1::ClientMessage::kRunSelectionComponents:
      return run_selection_components(client, seq, message.run_selection_components());
    default: return;
  }
}

void Session::run_label_job(ClientState& client, std::uint64_t seq, const v1::RunBrainbow* brainbow,
                            const v1::RunTracking* tracking) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot run label jobs"), seq);
  }
  if (services_.renderer == nullptr) {
    return send_error(client, core::make_error(core::ErrorCode::kUnsupported, "this server has no renderer"), seq);
  }
  if (labels_.job.job_id != 0) {
    return send_error(client, core::make_error(core::ErrorCode::kResourceExhausted,
                                               "a label job is already running; cancel it or wait for it"), seq);
  }
  const core::DatasetInfo& info = dataset_.dataset->info();
  const std::uint32_t channel = brainbow ? brainbow->channel_index() : tracking->channel_index();
  if (channel >= static_cast<std::uint32_t>(info.channel_count)) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such channel"), seq);
  }
  auto params = brainbow_params_from_proto(brainbow ? brainbow->params() : tracking->params(),
                                           brainbow ? LabelPresetUse::kBrainbow : LabelPresetUse::kTracking);
  if (!params) return send_error(client, params.error(), seq);
  const auto timepoints = static_cast<std::uint32_t>(info.timepoint_count);
  int first = 0;
  int last = 0;
  if (brainbow) {
    if (brainbow->timepoint() >= timepoints) return send_error(client, invalid("no such timepoint"), seq);
    first = last = static_cast<int>(brainbow->timepoint());
  } else {
    if (tracking->first_timepoint() >= tracking->last_timepoint() || tracking->last_timepoint() >= timepoints) {
      return send_error(client, invalid("tracking needs first < last within 0.." + std::to_string(timepoints - 1)), seq);
    }
    first = static_cast<int>(tracking->first_timepoint());
    last = static_cast<int>(tracking->last_timepoint());
  }
  // Brainbow of a channel streamed from disk, or too large for whole label volumes on the GPU,
  // runs tile by tile in the same render-thread job (label::TiledBrainbowRun, issue #9 p5).
  label::TrackParams track;
  if (tracking) track.min_overlap_voxels = std::max<std::uint64_t>(tracking->min_overlap_voxels(), 1);
  const bool streamed = dataset_.timepoint && channel < dataset_.timepoint->channels.size() &&
                        dataset_.timepoint->channels[channel] && dataset_.timepoint->channels[channel]->is_streamed();
  // Tracking a channel held whole first tries the render thread's whole volumes; when they do not
  // fit, the job goes on sparsely off the strand (on_too_large below). A streamed channel starts so.
  OffStrandLabelCompute sparse_tracking;
  if (tracking) {
    // The labeller's jobs run under this session's key (from the off-strand thread: the renderer
    // and the key are immutable). A job of a session already gone is dropped: the labeller ends as
    // cancelled; a closing session's cancel flag ends it too.
    label::ComputeSubmit submit = [weak = weak_from_this()](render::ComputeJob job) {
      if (auto self = weak.lock()) self->services_.renderer->submit_compute(self->render_key_, std::move(job));
    };
    sparse_tracking = sparse_tracking_compute(dataset_.dataset, dataset_.timepoint, channel, first, last,
                                              label::render_thread_labeller(std::move(submit), *params, kSliceBudgetMs),
                                              params->seed, track);
  }

  LabelJob& job = labels_.job;
  job.job_id = next_label_set_id.fetch_add(1);
  job.tracking = tracking != nullptr;
  job.channel = static_cast<int>(channel);
  job.first_timepoint = first;
  job.last_timepoint = last;
  job.cancelled = std::make_shared<std::atomic<bool>>(false);
  job.last_progress = {};
  if (tracking && streamed) {
    job.request_seq = seq;
    job.client_id = client.id;
    send_label_progress(job.job_id, 0.0, first, false, "", v1::JOB_STATE_QUEUED);
    return compute_label_job_off_strand(job.job_id, std::move(sparse_tracking));
  }

  label::LiveJobRequest request;
  request.set_id = job.job_id;
  request.dataset = dataset_.dataset;
  request.loaded = dataset_.timepoint;
  request.channel = static_cast<int>(channel);
  request.first_timepoint = first;
  request.last_timepoint = last;
  request.shown_timepoint = std::clamp(scene_.timepoint, first, last);
  request.tracking = tracking != nullptr;
  request.mip_shaded = labels_.set.id != 0 && labels_.set.mip_shaded;  // the display choice outlives a re-run
  request.params = std::move(*params);
  request.track = track;
  request.slice_budget_ms = kSliceBudgetMs;
  request.cancelled = job.cancelled;
  const std::uint64_t job_id = job.job_id;
  label::LiveJobCallbacks callbacks;
  callbacks.on_progress = [weak = weak_from_this(), job_id](const label::LiveProgress& p) {
    auto self = weak.lock();
    if (!self) return;
    asio::post(self->strand_, [self, job_id, p] {
      if (self->labels_.job.job_id != job_id) return;  // cancelled meanwhile
      self->send_label_progress(job_id, p.fraction, p.timepoint, false, "", v1::JOB_STATE_RUNNING);
    });
  };
  callbacks.on_finished = [weak = weak_from_this(), job_id](label::LiveLabelResult result, std::size_t shown) {
    auto self = weak.lock();
    if (!self) return;
    asio::post(self->strand_, [self, job_id, shown, result = std::make_shared<label::LiveLabelResult>(std::move(result))] {
      self->finish_label_job(job_id, std::move(*result), shown);
    });
  };
  callbacks.on_done = [weak = weak_from_this(), job_id](core::Status status) {
    if (status) return;  // success is reported by on_finished
    auto self = weak.lock();
    if (!self) return;
    asio::post(self->strand_, [self, job_id, error = status.error()] { self->fail_label_job(job_id, error); });
  };
  if (tracking) {
    callbacks.on_too_large = [weak = weak_from_this(), job_id, compute = std::move(sparse_tracking)](core::Error why) {
      auto self = weak.lock();
      if (!self) return;
      asio::post(self->strand_, [self, job_id, compute, why = std::move(why)] {
        if (self->closed_ || self->labels_.job.job_id != job_id) return;  // cancelled meanwhile
        log(LogLevel::kInfo, "session", "tracking sparsely", {{"session", self->id_}, {"detail", why.message}});
        self->compute_label_job_off_strand(job_id, compute);
      });
    };
  }
  labels_.job.request_seq = seq;
  labels_.job.client_id = client.id;
  send_label_progress(job.job_id, 0.0, first, false, "", v1::JOB_STATE_QUEUED);
  services_.renderer->submit_compute(render_key_, label::make_live_label_job(std::move(request), std::move(callbacks)));
}

void Session::run_selection_components(ClientState& client, std::uint64_t seq, const v1::RunSelectionComponents& run) {
  if (!dataset_.timepoint || run.channel_index() >= dataset_.timepoint->channels.size()) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such channel"), seq);
  }
  const auto c = static_cast<std::size_t>(run.channel_index());
  std::shared_ptr<const core::Volume> mask = c < selection_masks_.size() ? selection_masks_[c] : nullptr;
  if (!mask) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "the channel has no selection (paint one first)"), seq);
  }
  // Mask and channel are immutable and shared: the analysis runs off the strand (a streamed
  // channel is read one painted brick at a time).
  run_off_strand_label_job(
      client, seq, static_cast<int>(c), label::ComponentsOf::kSelection,
      [mask = std::move(mask), timepoint = dataset_.timepoint, c, six = run.six_connected()](
          const std::function<bool(double)>& progress) -> core::Result<label::LiveLabelResult> {
        label::SelectionComponentOptions options;
        options.connectivity = six ? label::Connectivity::k6 : label::Connectivity::k26;
        options.progress = progress;
        auto computed = label::selection_components(*mask, timepoint->channels[c].get(), options);
        if (!computed) return computed.error();
        return components_result(std::move(*computed), label::ComponentsOf::kSelection, timepoint->index, six);
      });
}

void Session::run_off_strand_label_job(ClientState& client, std::uint64_t seq, int channel, label::ComponentsOf kind,
                                       OffStrandLabelCompute compute) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot run label jobs"), seq);
  }
  if (labels_.job.job_id != 0) {
    return send_error(client, core::make_error(core::ErrorCode::kResourceExhausted,
                                               "a label job is already running; cancel it or wait for it"), seq);
  }
  LabelJob& job = labels_.job;
  job.job_id = next_label_set_id.fetch_add(1);
  job.tracking = false;
  job.components_of = kind;
  job.channel = channel;
  job.first_timepoint = job.last_timepoint = dataset_.timepoint ? dataset_.timepoint->index : scene_.timepoint;
  job.cancelled = std::make_shared<std::atomic<bool>>(false);
  job.last_progress = {};
  job.request_seq = seq;
  job.client_id = client.id;
  send_label_progress(job.job_id, 0.0, job.first_timepoint, false, "", v1::JOB_STATE_QUEUED);
  compute_label_job_off_strand(job.job_id, std::move(compute));
}

void Session::compute_label_job_off_strand(std::uint64_t job_id, OffStrandLabelCompute compute) {
  run_off_strand([weak = weak_from_this(), job_id, cancelled = labels_.job.cancelled, compute = std::move(compute)] {
    auto last_post = std::chrono::steady_clock::time_point{};
    const std::function<bool(double)> progress = [&weak, &last_post, job_id, cancelled](double fraction) {
      if (cancelled->load()) return false;
      const auto now = std::chrono::steady_clock::now();
      if (now - last_post < kProgressInterval) return true;  // called per brick: post now and then
      last_post = now;
      if (auto self = weak.lock()) {
        asio::post(self->strand_, [self, job_id, fraction] {
          const LabelJob& job = self->labels_.job;
          if (job.job_id != job_id) return;
          // A range's timepoints take equal shares of the fraction (one timepoint: its own).
          const int span = job.last_timepoint - job.first_timepoint + 1;
          const int timepoint = job.first_timepoint + std::clamp(static_cast<int>(fraction * span), 0, span - 1);
          self->send_label_progress(job_id, fraction, timepoint, false, "", v1::JOB_STATE_RUNNING);
        });
      }
      return true;
    };
    auto result = std::make_shared<core::Result<label::LiveLabelResult>>(compute(progress));
    auto self = weak.lock();
    if (!self) return;
    asio::post(self->strand_, [self, job_id, result] { self->finish_off_strand_label_job(job_id, std::move(*result)); });
  });
}

void Session::finish_off_strand_label_job(std::uint64_t job_id, core::Result<label::LiveLabelResult> result) {
  if (closed_ || labels_.job.job_id != job_id) return;  // cancelled meanwhile
  if (!result) return fail_label_job(job_id, result.error());
  if (services_.renderer == nullptr) return finish_label_job(job_id, std::move(*result), 0);  // table and CSV only
  // The overlay is uploaded on the render thread first, then the set replaces the session's one
  // (as a Brainbow job publishes its textures before its result arrives).
  // Dense IDs are shared between the session's set and the render thread's host copy, not copied.
  std::shared_ptr<const label::LabelVolume> dense;
  if (!result->labels.empty()) dense = std::make_shared<const label::LabelVolume>(std::move(result->labels.front()));
  result->labels.clear();
  auto shared = std::make_shared<label::LiveLabelResult>(std::move(*result));
  // A sparse tracking set shows the session's timepoint (clamped to its range) first.
  const bool series = !shared->sparse_series.empty();
  const std::size_t shown =
      series ? static_cast<std::size_t>(std::clamp(scene_.timepoint, shared->first_timepoint, shared->last_timepoint) -
                                        shared->first_timepoint)
             : 0;
  label::LabelSetUpload upload;
  upload.set_id = job_id;
  upload.channel = labels_.job.channel;
  upload.timepoint = dataset_.timepoint;
  upload.dense = dense;
  upload.sparse = series ? shared->sparse_series[shown] : shared->sparse_labels;
  upload.lookup = shared->lookup;
  upload.mip_shaded = labels_.set.id != 0 && labels_.set.mip_shaded;
  upload.cancelled = labels_.job.cancelled;
  services_.renderer->submit_compute(
      render_key_, label::make_label_set_job(std::move(upload), [weak = weak_from_this(), job_id, shared, dense, shown](core::Status status) {
        auto self = weak.lock();
        if (!self) return;
        asio::post(self->strand_, [self, job_id, shared, dense, shown, status = std::move(status)] {
          if (!status) return self->fail_label_job(job_id, status.error());
          self->finish_label_job(job_id, std::move(*shared), shown);
          if (self->labels_.set.id == job_id && dense) self->labels_.set.volumes.assign(1, dense);
        });
      }));
}

bool Session::cancel_label_job(std::uint64_t job_id) {
  if (job_id == 0 || labels_.job.job_id != job_id) return false;
  // The slice sees the flag and ends at its next call (the key's other compute jobs, e.g. paint
  // strokes, keep running: no cancel_compute).
  labels_.job.cancelled->store(true);
  send_label_progress(job_id, 0.0, labels_.job.first_timepoint, true, "cancelled", v1::JOB_STATE_CANCELLED);
  labels_.job = LabelJob{};
  return true;
}

void Session::fail_label_job(std::uint64_t job_id, const core::Error& error) {
  if (labels_.job.job_id != job_id) return;
  log(LogLevel::kWarning, "session", "label job failed", {{"session", id_}, {"detail", error.message}});
  // Clients see the cause without internals (no paths reach label errors).
  send_label_progress(job_id, 0.0, labels_.job.first_timepoint, true, error.message, v1::JOB_STATE_FAILED);
  labels_.job = LabelJob{};
}

void Session::finish_label_job(std::uint64_t job_id, label::LiveLabelResult result, std::size_t displayed) {
  if (closed_ || labels_.job.job_id != job_id) return;  // cancelled meanwhile
  const LabelJob job = labels_.job;
  send_label_progress(job_id, 1.0, job.last_timepoint, true, "", v1::JOB_STATE_DONE);
  labels_.job = LabelJob{};
  LabelSet& set = labels_.set;
  const bool mip_shaded = set.id != 0 && set.mip_shaded;  // the display choice outlives a re-run
  set = LabelSet{};
  set.id = job_id;
  set.job_id = job_id;
  set.channel = job.channel;
  set.result = std::move(result);
  set.volumes.reserve(set.result.labels.size());
  for (auto& volume : set.result.labels) {
    set.volumes.push_back(std::make_shared<const label::LabelVolume>(std::move(volume)));
  }
  set.result.labels.clear();
  set.displayed = displayed;
  set.mip_shaded = mip_shaded;
  set.revision = job_id;
  for (auto& client : clients_) send_label_state(client, true);
  label_display_changed();
  labels_follow_timepoint();  // the time slider may have moved while the job ran
}

void Session::labels_follow_timepoint() {
  LabelSet& set = labels_.set;
  if (set.id == 0) return;
  const int t = scene_.timepoint;
  const bool in_range = t >= set.result.first_timepoint && t <= set.result.last_timepoint;
  const std::size_t wanted = in_range ? static_cast<std::size_t>(t - set.result.first_timepoint) : set.displayed;
  if (in_range == set.in_range && wanted == set.displayed) return;
  set.in_range = in_range;
  set.displayed = wanted;
  if (in_range) set.highlighted = 0;  // a component ID of another timepoint may name another cell
  for (auto& client : clients_) send_label_state(client, true);
  if (services_.renderer == nullptr) return;
  // One timepoint (components, or Brainbow in tiles): its textures stay.
  if (set.result.components_of != label::ComponentsOf::kNone || set.result.in_tiles) return label_display_changed();
  const label::LabelDisplay display{set.id, set.show, set.highlighted, set.mip_shaded};
  auto job = !set.result.sparse_series.empty()
                 ? label::make_sparse_label_timepoint_job(display, in_range ? set.result.sparse_series[set.displayed] : nullptr,
                                                          set.result.lookup, {})
                 : label::make_label_timepoint_job(display, in_range ? set.volumes[set.displayed] : nullptr,
                                                   set.result.lookup, {});
  job.on_done = [weak = weak_from_this()](core::Status status) {
    auto self = weak.lock();
    if (!self) return;
    asio::post(self->strand_, [self, status = std::move(status)] {
      if (self->closed_) return;
      if (!status) {
        log(LogLevel::kWarning, "session", "label upload failed",
            {{"session", self->id_}, {"detail", status.error().message}});
      }
      self->version_++;
      self->request_render();
    });
  };
  services_.renderer->submit_compute(render_key_, std::move(job));
}

void Session::reset_labels() {
  if (labels_.job.job_id != 0) cancel_label_job(labels_.job.job_id);
  if (labels_.set.id == 0) return;
  if (services_.renderer != nullptr) {
    // Hides the old set's overlay; its textures go when the next set replaces the resource.
    services_.renderer->submit_compute(
        render_key_, label::make_label_display_job(label::LabelDisplay{labels_.set.id, false, 0, false}, {}));
  }
  labels_.set = LabelSet{};
  for (auto& client : clients_) send_label_state(client, false);
}

void Session::label_display_changed() {
  // The overlay lives on the render thread: a one-slice compute job publishes the set's display
  // settings there (after any running job of the key), then the next frame shows them.
  const LabelSet& set = labels_.set;
  if (services_.renderer == nullptr || set.id == 0) return;
  auto job = label::make_label_display_job(
      label::LabelDisplay{set.id, set.show && set.in_range, set.highlighted, set.mip_shaded}, {});
  job.on_done = [weak = weak_from_this()](core::Status) {
    auto self = weak.lock();
    if (!self) return;
    asio::post(self->strand_, [self] {
      if (self->closed_) return;
      self->version_++;
      self->request_render();
    });
  };
  services_.renderer->submit_compute(render_key_, std::move(job));
}

void Session::send_label_progress(std::uint64_t job_id, double fraction, int timepoint, bool finished,
                                  const std::string& message, v1::JobState state) {
  const auto now = std::chrono::steady_clock::now();
  LabelJob& job = labels_.job;
  if (!finished && job.job_id == job_id && fraction > 0.0 && now - job.last_progress < kProgressInterval) return;
  if (job.job_id == job_id) job.last_progress = now;
  v1::ServerMessage m;
  v1::JobProgress* p = m.mutable_job_progress();
  p->set_job_id(job_id);
  const std::string channel_name = "channel " + std::to_string(job.channel + 1);
  const bool components = job.components_of != label::ComponentsOf::kNone;
  p->set_kind(components ? "components" : job.tracking ? "tracking" : "brainbow");
  p->set_title(job.components_of == label::ComponentsOf::kSelection ? "Components of the selection of " + channel_name
               : job.tracking ? "Tracking " + channel_name + ", t " + std::to_string(job.first_timepoint) + "–" +
                                    std::to_string(job.last_timepoint)
                              : "Brainbow of " + channel_name);
  p->set_state(finished ? state : v1::JOB_STATE_RUNNING);
  p->set_fraction(static_cast<float>(std::clamp(fraction, 0.0, 1.0)));
  p->set_message(message.empty() ? "timepoint " + std::to_string(timepoint) : message);
  p->set_cancellable(!finished);
  p->set_request_seq(job.request_seq);
  p->set_client_id(job.client_id);
  const OutboundMessage out = control_message(m);
  for (auto& client : clients_) send_control(client, out);
}

void Session::send_label_state(ClientState& client, bool with_first_page) {
  const LabelSet& set = labels_.set;
  v1::ServerMessage m;
  v1::LabelState* s = m.mutable_label_state();
  s->set_label_set_id(set.id);
  if (set.id != 0) {
    s->set_kind(set.result.components_of == label::ComponentsOf::kSelection ? v1::LABEL_SET_KIND_SELECTION_COMPONENTS
                : set.result.tracking                                       ? v1::LABEL_SET_KIND_TRACKING
                                                                            : v1::LABEL_SET_KIND_BRAINBOW);
    s->set_channel_index(static_cast<std::uint32_t>(set.channel));
    s->set_first_timepoint(static_cast<std::uint32_t>(set.result.first_timepoint));
    s->set_last_timepoint(static_cast<std::uint32_t>(set.result.last_timepoint));
    s->set_displayed_timepoint(static_cast<std::uint32_t>(set.displayed_timepoint()));
    s->set_component_count(static_cast<std::uint32_t>(set.result.components[set.displayed].count()));
    s->set_show_labels(set.show);
    s->set_render(set.mip_shaded ? v1::LABEL_RENDER_MIP_SHADED : v1::LABEL_RENDER_DVR);
    s->set_highlighted_component(set.highlighted);
    s->set_job_id(set.job_id);
  }
  send_control(client, control_message(m));
  if (!with_first_page || set.id == 0) return;
  v1::ServerMessage page;
  v1::ComponentList* list = page.mutable_component_list();
  list->set_label_set_id(set.id);
  list->set_channel_index(static_cast<std::uint32_t>(set.channel));
  list->set_timepoint(static_cast<std::uint32_t>(set.displayed_timepoint()));
  component_page_to_proto(set.result.components[set.displayed], set.result.colors, v1::COMPONENT_SORT_VOXELS, 0,
                          kMaxComponentPage, list);
  send_control(client, control_message(page));
  if (set.result.tracking) {
    v1::ServerMessage tracks;
    tracks.mutable_tracks()->set_label_set_id(set.id);
    tracks_to_proto(set.result.tracks.tracks, set.result.tracks.points, set.result.tracks.events,
                    set.result.tracks.optimal, tracks.mutable_tracks());
    send_control(client, control_message(tracks));
  }
}

core::Status Session::check_label_set(std::uint64_t label_set_id) const {
  if (labels_.set.id == 0 || label_set_id != labels_.set.id) {
    return core::make_error(core::ErrorCode::kNotFound, "no such label set (run Brainbow or components first)");
  }
  return {};
}

void Session::highlight_component(ClientState& client, std::uint64_t seq, const v1::HighlightComponent& h) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot highlight"), seq);
  }
  if (auto s = check_label_set(h.label_set_id()); !s) return send_error(client, s.error(), seq);
  LabelSet& set = labels_.set;
  if (h.component_id() != 0 && set.result.components[set.displayed].find(h.component_id()) == nullptr) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no such component"), seq);
  }
  if (set.highlighted == h.component_id()) return;
  set.highlighted = h.component_id();
  for (auto& c : clients_) send_label_state(c, false);
  label_display_changed();
}

void Session::set_label_display(ClientState& client, std::uint64_t seq, const v1::SetLabelDisplay& d) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot change labels"), seq);
  }
  if (auto s = check_label_set(d.label_set_id()); !s) return send_error(client, s.error(), seq);
  if (d.render() != v1::LABEL_RENDER_UNSPECIFIED && d.render() != v1::LABEL_RENDER_DVR &&
      d.render() != v1::LABEL_RENDER_MIP_SHADED) {
    return send_error(client, invalid("unknown label rendering"), seq);
  }
  LabelSet& set = labels_.set;
  const bool mip = d.render() == v1::LABEL_RENDER_UNSPECIFIED ? set.mip_shaded : d.render() == v1::LABEL_RENDER_MIP_SHADED;
  if (set.show == d.show_labels() && set.mip_shaded == mip) return;
  set.show = d.show_labels();
  set.mip_shaded = mip;
  for (auto& c : clients_) send_label_state(c, false);
  label_display_changed();
}

void Session::send_component_page(ClientState& client, std::uint64_t seq, const v1::RequestComponents& r) {
  if (auto s = check_label_set(r.label_set_id()); !s) return send_error(client, s.error(), seq);
  if (r.sort() != v1::COMPONENT_SORT_UNSPECIFIED && r.sort() != v1::COMPONENT_SORT_VOXELS &&
      r.sort() != v1::COMPONENT_SORT_ID) {
    return send_error(client, invalid("unknown component order"), seq);
  }
  const LabelSet& set = labels_.set;
  v1::ServerMessage m;
  v1::ComponentList* list = m.mutable_component_list();
  list->set_label_set_id(set.id);
  list->set_channel_index(static_cast<std::uint32_t>(set.channel));
  list->set_timepoint(static_cast<std::uint32_t>(set.displayed_timepoint()));
  list->set_request_seq(seq);
  component_page_to_proto(set.result.components[set.displayed], set.result.colors, r.sort(), r.offset(), r.limit(), list);
  send_control(client, control_message(m));
}

void Session::send_label_csv(ClientState& client, std::uint64_t seq, const v1::RequestLabelCsv& r) {
  if (auto s = check_label_set(r.label_set_id()); !s) return send_error(client, s.error(), seq);
  const LabelSet& set = labels_.set;
  std::string csv;
  std::string name;
  switch (r.kind()) {
    case v1::LABEL_CSV_KIND_COMPONENTS:
      csv = label::components_csv(set.result.components[set.displayed]);
      name = "components_t" + std::to_string(set.displayed_timepoint()) + ".csv";
      break;
    case v1::LABEL_CSV_KIND_TRACKS:
      if (!set.result.tracking) return send_error(client, invalid("this label set has no tracks"), seq);
      csv = label::tracks_csv(set.result.tracks.points);
      name = "tracks.csv";
      break;
    case v1::LABEL_CSV_KIND_TRACK_EVENTS:
      if (!set.result.tracking) return send_error(client, invalid("this label set has no tracks"), seq);
      csv = label::track_events_csv(set.result.tracks.events);
      name = "track_events.csv";
      break;
    default: return send_error(client, invalid("unknown CSV kind"), seq);
  }
  v1::ServerMessage m;
  v1::LabelCsv* out = m.mutable_label_csv();
  out->set_label_set_id(set.id);
  out->set_kind(r.kind());
  out->set_filename(name);
  out->set_request_seq(seq);
  csv_to_proto(std::move(csv), out);
  send_control(client, control_message(m));
}

}  // namespace fluocast::session
