// Session: time series (SetTimepoint, Playback). A timepoint becomes the scene's only once its
// data is in memory, so a frame never shows a timepoint that is still being read: when the disk
// is slower than the playback rate, playback waits for the read (and renders skip timepoints
// when the GPU is slower, since the newest state always wins). Reads run on the catalog's pool
// and post back; the strand never waits on disk.
//
// Derived channels of a time series are recipes (derived_channel.hpp): a timepoint
// read from the dataset is completed by them off the strand before it becomes the scene's, so
// the derivation is part of the timepoint's load (one in flight; playback waits for it like for a
// slow read). A few completed timepoints are kept for scrubbing back, under a byte bound.
#include <algorithm>
#include <chrono>

#include <boost/asio/post.hpp>

#include "session/dataset_catalog.hpp"
#include "session/log.hpp"
#include "session/scene_codec.hpp"
#include "session/session.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;
namespace asio = boost::asio;

namespace {
constexpr auto kReadRetryDelay = std::chrono::milliseconds(20);
}

std::shared_ptr<const core::Timepoint> Session::cached_timepoint(int t) const {
  if (dataset_.timepoint && dataset_.timepoint->index == t) return dataset_.timepoint;
  if (!series_recipes_.empty()) return derived_timepoint(t);  // the store's copy lacks them
  if (dataset_.stored) return dataset_.stored->cached(t);
  return nullptr;
}

bool Session::time_waits_for_channel() const {
  return !derived_jobs_.empty() && dataset_.dataset->info().timepoint_count > 1;
}

std::shared_ptr<const core::Timepoint> Session::derived_timepoint(int t) const {
  const std::size_t complete = static_cast<std::size_t>(dataset_channels_) + series_recipes_.size();
  for (const auto& kept : derived_timepoints_) {
    if (kept->index == t && kept->channels.size() == complete) return kept;
  }
  return nullptr;
}

void Session::remember_derived_timepoint(std::shared_ptr<const core::Timepoint> timepoint) {
  std::erase_if(derived_timepoints_, [&](const auto& kept) { return kept->index == timepoint->index; });
  derived_timepoints_.insert(derived_timepoints_.begin(), std::move(timepoint));
  const auto derived_bytes = [this](const core::Timepoint& tp) {
    std::size_t bytes = 0;
    for (std::size_t c = static_cast<std::size_t>(dataset_channels_); c < tp.channels.size(); ++c) {
      bytes += tp.channels[c]->byte_size();
    }
    return bytes;
  };
  // The newest stays (it is usually the one shown, held anyway); older ones go past the bound.
  std::size_t total = 0;
  for (std::size_t i = 0; i < derived_timepoints_.size(); ++i) {
    total += derived_bytes(*derived_timepoints_[i]);
    if (i > 0 && total > options_.derived_timepoint_cache_bytes) {
      derived_timepoints_.resize(i);
      break;
    }
  }
}

void Session::forget_series_recipes() {
  series_recipes_.clear();
  series_base_ = nullptr;
  derived_timepoints_.clear();
}

void Session::derive_series_timepoint(std::uint64_t generation, int t, std::shared_ptr<const core::Timepoint> partial) {
  timepoint_load_in_flight_ = true;
  // The recipes are copied: ones added meanwhile are made when the result comes back short.
  run_off_strand([weak = weak_from_this(), generation, t, partial = std::move(partial), recipes = series_recipes_,
                  dataset_channels = dataset_channels_]() mutable {
    auto self = weak.lock();
    if (!self) return;
    auto completed = apply_derived_recipes(std::move(partial), recipes, dataset_channels);
    if (!completed) {
      completed = core::make_error(completed.error().code,
                                   "its new channels could not be made: " + completed.error().message);
    }
    asio::post(self->strand_, [self, generation, t, completed = std::move(completed)]() mutable {
      self->timepoint_load_in_flight_ = false;
      const std::size_t complete = static_cast<std::size_t>(self->dataset_channels_) + self->series_recipes_.size();
      if (completed && generation == self->dataset_generation_ && (*completed)->channels.size() == complete) {
        self->remember_derived_timepoint(*completed);
      }
      self->on_timepoint_loaded(generation, t, std::move(completed));
    });
  });
}

void Session::set_timepoint(ClientState& client, std::uint64_t seq, const v1::SetTimepoint& set) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot change the timepoint"), seq);
  }
  const int count = dataset_.dataset->info().timepoint_count;
  if (set.timepoint() >= static_cast<std::uint32_t>(count)) {
    return send_error(client, core::make_error(core::ErrorCode::kInvalidArgument,
                                               "timepoint " + std::to_string(set.timepoint()) + " is outside 0.." +
                                                   std::to_string(count - 1)),
                      seq);
  }
  if (options_.quality.tier_switching) {
    // Scrubbing is interactive input: cheaper frames until the slider rests.
    tier_ = stream::QualityTier::kInteractive;
    arm_still_timer();
  }
  want_timepoint(static_cast<int>(set.timepoint()), client.id);
}

void Session::apply_playback(ClientState& client, std::uint64_t seq, const v1::Playback& message) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot control playback"), seq);
  }
  auto playback = playback_from_proto(message, scene_.playback);
  if (!playback) return send_error(client, playback.error(), seq);
  if (playback->playing && dataset_.dataset->info().timepoint_count < 2) {
    return send_error(client, core::make_error(core::ErrorCode::kInvalidArgument, "the dataset has a single timepoint"),
                      seq);
  }
  const core::PlaybackParams old = scene_.playback;
  if (playback->playing == old.playing && playback->fps == old.fps && playback->loop == old.loop) return;
  scene_.playback = *playback;
  scene_.revision++;
  broadcast_scene_state(client.id);
  schedule_save();
  if (!playback->playing) {
    playback_timer_.cancel();
    playback_timer_armed_ = false;
  } else if (!old.playing || playback->fps != old.fps) {
    // Play at the end of a non-looping series starts over.
    if (!old.playing && !playback->loop && scene_.timepoint + 1 >= dataset_.dataset->info().timepoint_count) {
      want_timepoint(0, client.id);
    }
    start_playback_clock();
  }
}

void Session::start_playback_clock() {
  playback_timer_.cancel();
  playback_timer_armed_ = false;
  next_tick_ = std::chrono::steady_clock::now();
  prefetch_after(scene_.timepoint);
  arm_playback_timer();
}

void Session::arm_playback_timer() {
  if (closed_ || !scene_.playback.playing || playback_timer_armed_) return;
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / scene_.playback.fps));
  // Drift-free while on time; after a stall the next tick is one period from now (no burst).
  next_tick_ = std::max(next_tick_ + period, std::chrono::steady_clock::now());
  playback_timer_armed_ = true;
  playback_timer_.expires_at(next_tick_);
  playback_timer_.async_wait([weak = weak_from_this()](const boost::system::error_code& ec) {
    if (ec) return;
    if (auto self = weak.lock()) {
      self->playback_timer_armed_ = false;
      self->on_playback_tick();
    }
  });
}

void Session::on_playback_tick() {
  if (closed_ || !scene_.playback.playing || clients_.empty()) return;  // resumes on the next join
  const int count = dataset_.dataset->info().timepoint_count;
  if (wanted_timepoint_) {
    // The previous timepoint is still being read (disk slower than the rate): wait for it.
    load_wanted_timepoint();
    arm_playback_timer();
    return;
  }
  int next = scene_.timepoint + 1;
  if (next >= count) {
    if (!scene_.playback.loop) return stop_playback("end of the series");
    next = 0;
  }
  want_timepoint(next, 0);
  arm_playback_timer();
}

void Session::stop_playback(std::string_view reason) {
  if (!scene_.playback.playing) return;
  scene_.playback.playing = false;
  scene_.revision++;
  playback_timer_.cancel();
  playback_timer_armed_ = false;
  log(LogLevel::kInfo, "session", "playback stopped", {{"session", id_}, {"reason", std::string(reason)}});
  broadcast_scene_to_all(false);
  schedule_save();
}

void Session::want_timepoint(int t, ClientId requester) {
  if (t == scene_.timepoint && !wanted_timepoint_) return;
  if (time_waits_for_channel()) {
    // Shown once the new channel is in (the newest wish wins).
    wanted_timepoint_ = t;
    wanted_by_ = requester;
    return;
  }
  if (auto data = cached_timepoint(t)) {
    wanted_timepoint_.reset();
    const bool announce = requester != 0;
    show_timepoint(t, std::move(data));
    if (announce) broadcast_scene_state(requester);
    return;
  }
  wanted_timepoint_ = t;
  wanted_by_ = requester;
  load_wanted_timepoint();
}

void Session::load_wanted_timepoint() {
  if (!wanted_timepoint_ || timepoint_load_in_flight_ || closed_ || time_waits_for_channel()) return;
  const int t = *wanted_timepoint_;
  if (auto derived = derived_timepoint(t); derived && !series_recipes_.empty()) {
    return on_timepoint_loaded(dataset_generation_, t, std::move(derived));
  }
  if (!dataset_.stored) {
    // In-memory datasets (demo, tests) answer at once; their derived channels are made off the
    // strand (on_timepoint_loaded), so the dataset's own timepoint is read here.
    auto result = series_base_ ? series_base_(t) : dataset_.dataset->timepoint(t);
    return on_timepoint_loaded(dataset_generation_, t, std::move(result));
  }
  if (services_.catalog == nullptr) {
    return on_timepoint_loaded(dataset_generation_, t,
                               core::make_error(core::ErrorCode::kInternal, "no reader for this dataset"));
  }
  timepoint_load_in_flight_ = true;
  const bool queued = services_.catalog->read_async(
      dataset_.stored, t,
      [weak = weak_from_this(), generation = dataset_generation_, t](
          core::Result<std::shared_ptr<const core::Timepoint>> result) {
        auto self = weak.lock();
        if (!self) return;
        asio::post(self->strand_, [self, generation, t, result = std::move(result)]() mutable {
          self->timepoint_load_in_flight_ = false;
          self->on_timepoint_loaded(generation, t, std::move(result));
        });
      });
  if (!queued) {
    // The read pool is saturated (many sessions seeking at once): try again shortly.
    timepoint_load_in_flight_ = false;
    timepoint_retry_timer_.expires_after(kReadRetryDelay);
    timepoint_retry_timer_.async_wait([weak = weak_from_this()](const boost::system::error_code& ec) {
      if (ec) return;
      if (auto self = weak.lock()) self->load_wanted_timepoint();
    });
  }
}

void Session::on_timepoint_loaded(std::uint64_t generation, int t,
                                  core::Result<std::shared_ptr<const core::Timepoint>> result) {
  if (closed_) return;
  if (generation != dataset_generation_ || wanted_timepoint_ != t) {
    load_wanted_timepoint();  // stale (another dataset, or a newer seek): the newest wish next
    return;
  }
  // A new channel is being made for the shown timepoint: this one waits (read again after it).
  if (time_waits_for_channel()) return;
  if (result && *result && !series_recipes_.empty() &&
      (*result)->channels.size() < static_cast<std::size_t>(dataset_channels_) + series_recipes_.size()) {
    return derive_series_timepoint(generation, t, std::move(*result));
  }
  const ClientId requester = wanted_by_;
  wanted_timepoint_.reset();
  wanted_by_ = 0;
  if (!result) {
    log(LogLevel::kWarning, "session", "timepoint read failed",
        {{"session", id_}, {"timepoint", std::to_string(t)}, {"detail", result.error().message}});
    const core::Error error = core::make_error(result.error().code, "timepoint " + std::to_string(t) +
                                                                        " could not be read: " + result.error().message);
    for (auto& client : clients_) send_error(client, error, 0);
    stop_playback("read error");
    return;
  }
  show_timepoint(t, std::move(*result));
  if (requester != 0) broadcast_scene_state(requester);
}

void Session::show_timepoint(int t, std::shared_ptr<const core::Timepoint> data) {
  dataset_.timepoint = std::move(data);
  scene_.timepoint = t;
  scene_.revision++;
  version_++;
  notify_independent_views(nullptr, 0, false);  // clients looking around see the new timepoint too
  labels_follow_timepoint();  // a tracking run's labels of this timepoint (or hidden outside its range)
  schedule_save();
  request_render();
  if (scene_.playback.playing) {
    prefetch_after(t);
    derive_ahead_of(t);
  }
}

void Session::derive_ahead_of(int t) {
  const int count = dataset_.dataset->info().timepoint_count;
  const int next = t + 1 < count ? t + 1 : (scene_.playback.loop ? 0 : -1);
  if (series_recipes_.empty() || derive_ahead_in_flight_ || next < 0 || next == t || derived_timepoint(next)) return;
  // Never waits on disk here: only a timepoint already in memory (the store's cache; an in-memory
  // dataset's own) is completed ahead; others are read and completed when the tick comes.
  std::shared_ptr<const core::Timepoint> base;
  if (dataset_.stored) {
    base = dataset_.stored->cached(next);
  } else if (auto read = series_base_(next)) {
    base = std::move(*read);
  }
  if (!base) return;
  derive_ahead_in_flight_ = true;
  run_off_strand([weak = weak_from_this(), generation = dataset_generation_, base = std::move(base),
                  recipes = series_recipes_, dataset_channels = dataset_channels_]() mutable {
    auto self = weak.lock();
    if (!self) return;
    auto completed = apply_derived_recipes(std::move(base), recipes, dataset_channels);
    asio::post(self->strand_, [self, generation, completed = std::move(completed)]() mutable {
      self->derive_ahead_in_flight_ = false;
      const std::size_t complete = static_cast<std::size_t>(self->dataset_channels_) + self->series_recipes_.size();
      // A failure is reported when the tick loads that timepoint itself.
      if (self->closed_ || !completed || generation != self->dataset_generation_ ||
          (*completed)->channels.size() != complete) {
        return;
      }
      self->remember_derived_timepoint(*completed);
    });
  });
}

void Session::prefetch_after(int t) {
  if (!dataset_.stored || options_.prefetch_timepoints <= 0) return;
  dataset_.stored->prefetch(t, options_.prefetch_timepoints, scene_.playback.loop);
}

void Session::resume_time_on_join() {
  load_wanted_timepoint();  // a restored session's saved timepoint
  if (scene_.playback.playing && !playback_timer_armed_) start_playback_clock();
}

void Session::broadcast_scene_to_all(bool with_dataset) {
  v1::ServerMessage message;
  auto* state = message.mutable_scene_state();
  scene_to_proto(scene_, dataset_.name, state->mutable_scene());
  if (with_dataset) dataset_info_to_proto(dataset_.dataset->info(), state->mutable_dataset());
  const OutboundMessage out = control_message(message);
  for (auto& client : clients_) send_control(client, out);
}

}  // namespace fluocast::session
