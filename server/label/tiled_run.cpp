#include "label/tiled_run.hpp"

#include <algorithm>
#include <chrono>
#include <system_error>
#include <thread>
#include <utility>

#include "label/live_run.hpp"

namespace fluocast::label {

namespace {
using Clock = std::chrono::steady_clock;
}

core::Result<std::unique_ptr<TiledBrainbowRun>> TiledBrainbowRun::create(gpu::ShaderLibrary& shaders,
                                                                        std::shared_ptr<const core::Volume> channel,
                                                                        BrainbowParams params, TiledBrainbowOptions options) {
  auto tiles = TiledBrainbow::create(std::move(channel), std::move(params), options);
  if (!tiles) return tiles.error();
  std::unique_ptr<TiledBrainbowRun> run(new TiledBrainbowRun());
  run->shaders_ = &shaders;
  run->tiles_ = std::move(*tiles);
  if (auto s = run->start_read(); !s) return s.error();
  return run;
}

TiledBrainbowRun::~TiledBrainbowRun() = default;

core::Status TiledBrainbowRun::start_read() {
  read_.reset();
  auto tile = tiles_->next_tile();
  if (!tile) {
    all_given_ = true;
    return {};
  }
  auto promise = std::make_shared<std::promise<core::Result<TileIntensity>>>();
  read_ = promise->get_future();
  const std::shared_ptr<const core::Volume>& channel = tiles_->channel();
  if (channel->is_streamed()) {
    // A file read: on its own thread, which holds what it needs (a cancelled run drops the result).
    try {
      std::thread([promise, channel, scale = tiles_->inverse_scale(), threshold = tiles_->params().foreground_threshold,
                   box = *tile] { promise->set_value(read_brainbow_tile(*channel, scale, threshold, box)); })
          .detach();
      return {};
    } catch (const std::system_error&) {
      // No thread to be had: read here instead.
    }
  }
  promise->set_value(tiles_->read_tile(*tile));
  return {};
}

core::Status TiledBrainbowRun::start_tile() {
  core::Result<TileIntensity> data = read_->get();
  read_.reset();
  if (!data) return data.error();
  current_ = std::move(*data);
  if (current_->empty()) {  // no foreground in its box after all: nothing for the GPU
    const TileIntensity done = std::move(*current_);
    current_.reset();
    if (auto s = tiles_->add(done, LabelVolume()); !s) return s;
    return start_read();
  }
  auto job = GpuLabelJob::create_brainbow(*shaders_, current_->normalized, current_->tile.size(), glm::dvec3(1.0),
                                          tiles_->params());
  if (!job) return job.error();
  job_ = std::make_unique<GpuLabelJob>(std::move(*job));
  current_->normalized = {};  // uploaded; the storage values stay for the statistics
  return start_read();        // the next tile is read while this one is labelled
}

core::Result<TiledProgress> TiledBrainbowRun::step(double budget_ms) {
  TiledProgress progress;
  progress.tiles_total = tiles_->tiles_total();
  const auto report = [&](double within_tile) {
    progress.tiles_done = tiles_->tiles_handled();
    progress.fraction = std::min(1.0, tiles_->fraction() + within_tile / static_cast<double>(std::max<std::size_t>(progress.tiles_total, 1)));
    progress.finished = finished_;
    return progress;
  };
  if (finished_) return report(0.0);
  const auto start = Clock::now();
  if (!job_) {
    // Still reading: wait a little (not a busy loop against the reader), then let frames go on.
    if (read_ && read_->wait_for(std::chrono::milliseconds(2)) != std::future_status::ready) return report(0.0);
    if (read_) {
      if (auto s = start_tile(); !s) return s.error();
    }
    if (!job_) {  // an empty tile was stitched, or nothing is left
      finished_ = !read_ && all_given_;
      return report(0.0);
    }
  }
  auto p = job_->step(iterations_per_step_);
  if (!p) return p.error();
  glFinish();  // the budget is GPU time
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  iterations_per_step_ = next_slice_iterations(iterations_per_step_, ms, budget_ms);
  if (!p->finished) return report(p->fraction());
  auto labels = job_->read_labels();
  job_.reset();
  if (!labels) return labels.error();
  const TileIntensity done = std::move(*current_);
  current_.reset();
  if (auto s = tiles_->add(done, *labels); !s) return s.error();
  if (!read_ && all_given_) finished_ = true;
  return report(0.0);
}

core::Result<TiledBrainbowResult> TiledBrainbowRun::finish() {
  if (!finished_) return core::make_error(core::ErrorCode::kInternal, "the tiled Brainbow run has not finished");
  return tiles_->finish();
}

}  // namespace fluocast::label
