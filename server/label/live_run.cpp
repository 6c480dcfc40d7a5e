#include "label/live_run.hpp"

#include <algorithm>
#include <chrono>

namespace fluocast::label {

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kMaxIterationsPerStep = 64;

core::Error invalid(std::string message) { return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message)); }

}  // namespace

core::Status check_live_tracking_bytes(std::size_t voxels, int first, int last) {
  const std::uint64_t bytes = static_cast<std::uint64_t>(voxels) * 4u * static_cast<std::uint64_t>(last - first + 1);
  if (bytes > kMaxLiveTrackingBytes) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "this range is too large to track live (" + std::to_string(bytes >> 20) +
                                " MiB of labels); use fewer timepoints or `fluocast track`");
  }
  return {};
}

int next_slice_iterations(int iterations, double elapsed_ms, double budget_ms) {
  const double scale = elapsed_ms > 0.05 ? budget_ms / elapsed_ms : 2.0;
  return std::clamp(static_cast<int>(iterations * std::clamp(scale, 0.5, 2.0)), 1, kMaxIterationsPerStep);
}

core::Result<LiveLabelRun> LiveLabelRun::brainbow(gpu::ShaderLibrary& shaders, std::shared_ptr<const core::Volume> volume,
                                                  int timepoint, BrainbowParams params) {
  if (!volume) return invalid("no volume to label");
  if (auto s = validate(params); !s) return s.error();
  LiveLabelRun run;
  run.shaders_ = &shaders;
  run.params_ = std::move(params);
  run.first_ = run.last_ = run.t_ = timepoint;
  run.volume_ = std::move(volume);
  run.result_.first_timepoint = run.result_.last_timepoint = timepoint;
  if (auto s = run.start_timepoint(); !s) return s.error();
  return run;
}

core::Result<LiveLabelRun> LiveLabelRun::tracking(gpu::ShaderLibrary& shaders, VolumeSource source, int first, int last,
                                                  BrainbowParams params, TrackParams track) {
  if (!source) return invalid("no timepoints to track");
  if (first < 0 || last <= first) return invalid("tracking needs a first timepoint before the last");
  if (auto s = validate(params); !s) return s.error();
  LiveLabelRun run;
  run.shaders_ = &shaders;
  run.source_ = std::move(source);
  run.params_ = std::move(params);
  run.tracking_ = true;
  run.first_ = run.t_ = first;
  run.last_ = last;
  run.tracker_ = std::make_unique<Tracker>(track);
  run.result_.tracking = true;
  run.result_.first_timepoint = first;
  run.result_.last_timepoint = last;
  auto volume = run.source_(first);
  if (!volume) return volume.error();
  if (auto s = check_live_tracking_bytes((*volume)->voxel_count(), first, last); !s) return s.error();
  run.volume_ = std::move(*volume);
  if (auto s = run.start_timepoint(); !s) return s.error();
  return run;
}

core::Status LiveLabelRun::start_timepoint() {
  // A fresh seed per timepoint would rename every ID; tracking renames them anyway, so keep the
  // user's seed: the same request gives the same result.
  auto job = GpuLabelJob::create_brainbow(*shaders_, *volume_, params_);
  if (!job) return job.error();
  job_ = std::make_unique<GpuLabelJob>(std::move(*job));
  return {};
}

core::Status LiveLabelRun::end_timepoint() {
  auto raw = job_->read_labels();
  job_.reset();
  if (!raw) return raw.error();
  LabelVolume labels;
  if (tracking_) {
    auto renamed = tracker_->add_timepoint(*raw);
    if (!renamed) return renamed.error();
    labels = std::move(*renamed);
  } else {
    labels = compact_ids(*raw);
  }
  auto table = analyze_components(labels, volume_.get());
  if (!table) return table.error();
  result_.labels.push_back(std::move(labels));
  result_.components.push_back(std::move(*table));
  volume_.reset();
  return {};
}

core::Result<LiveProgress> LiveLabelRun::step(double budget_ms) {
  if (finished_) return LiveProgress{1.0, last_, true};
  const auto start = Clock::now();
  if (!job_) {
    auto volume = source_(t_);
    if (!volume) return volume.error();
    volume_ = std::move(*volume);
    if (auto s = start_timepoint(); !s) return s.error();
  }
  auto p = job_->step(iterations_per_step_);
  if (!p) return p.error();
  glFinish();  // the budget is GPU time: wait for this slice before the next frame
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  iterations_per_step_ = next_slice_iterations(iterations_per_step_, ms, budget_ms);
  const int span = last_ - first_ + 1;
  const int done_timepoints = t_ - first_;
  LiveProgress progress;
  progress.timepoint = t_;
  progress.fraction = (done_timepoints + (p->finished ? 1.0 : p->fraction())) / span;
  if (p->finished) {
    if (auto s = end_timepoint(); !s) return s.error();
    if (t_ == last_) {
      finished_ = true;
      progress.finished = true;
    } else {
      ++t_;
    }
  }
  return progress;
}

core::Result<LiveLabelResult> LiveLabelRun::finish() {
  if (!finished_) return core::make_error(core::ErrorCode::kInternal, "the label run has not finished");
  std::vector<const LabelVolume*> volumes;
  for (const auto& l : result_.labels) volumes.push_back(&l);
  auto colors = assign_colors(volumes, params_.seed);
  if (!colors) return colors.error();
  auto lookup = dense_color_lookup(*colors);
  if (!lookup) return lookup.error();
  result_.colors = std::move(*colors);
  result_.lookup = std::move(*lookup);
  if (tracking_) {
    LiveTracks& out = result_.tracks;
    out.tracks = tracker_->tracks();
    out.points = tracker_->points();
    out.events = tracker_->events();
    out.optimal = tracker_->all_matchings_optimal();
    shift_timepoints(first_, out.tracks, out.points, out.events);  // the tracker counts from 0
  }
  return std::move(result_);
}

}  // namespace fluocast::label
