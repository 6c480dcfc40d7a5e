// Session: ListDatasets and OpenDataset. Listing and opening read the disk, so both run on the
// catalog's pool and post back to the strand; a failed or cancelled open leaves the session's
// dataset, scene and frames exactly as they were.
#include <boost/asio/post.hpp>

#include "io/read_progress.hpp"
#include "render/default_scene.hpp"
#include "session/dataset_catalog.hpp"
#include "session/log.hpp"
#include "session/mask_store.hpp"
#include "session/scene_codec.hpp"
#include "session/session.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;
namespace asio = boost::asio;

struct Session::DatasetLoad {
  JobEntry job;
  std::shared_ptr<io::ReadProgress> progress;
};

void Session::list_datasets(ClientState& client, std::uint64_t seq) {
  if (services_.catalog == nullptr) {
    // No --data-root: there is nothing to list.
    v1::ServerMessage reply;
    reply.mutable_dataset_list();
    return send_control(client, control_message(reply));
  }
  const ClientId id = client.id;
  const bool queued = services_.catalog->list_async([weak = weak_from_this(), id](CatalogListing listing) {
    auto self = weak.lock();
    if (!self) return;
    v1::ServerMessage reply;
    listing_to_proto(listing, reply.mutable_dataset_list());
    asio::post(self->strand_, [self, id, reply = std::move(reply)] {
      if (ClientState* c = self->find_client(id); c != nullptr && !self->closed_) {
        self->send_control(*c, control_message(reply));
      }
    });
  });
  if (!queued) {
    send_error(client, core::make_error(core::ErrorCode::kResourceExhausted, "the server is busy; list again shortly"), seq);
  }
}

void Session::open_dataset(ClientState& client, std::uint64_t seq, const v1::OpenDataset& open) {
  if (!may_change_scene(client.role)) {
    return send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot open datasets"), seq);
  }
  if (services_.catalog == nullptr) {
    return send_error(client, core::make_error(core::ErrorCode::kNotFound, "this server has no data roots"), seq);
  }
  if (open.path().empty() || open.path().size() > 4096) {
    return send_error(client, core::make_error(core::ErrorCode::kInvalidArgument, "dataset path must be 1..4096 bytes"),
                      seq);
  }
  if (dataset_open_in_flight_) {
    return send_error(client, core::make_error(core::ErrorCode::kResourceExhausted, "another dataset is being opened"),
                      seq);
  }
  const ClientId id = client.id;
  // Every client's job list shows the load with its fraction and a Cancel (issue #7: long jobs
  // show progress bars with cancel).
  auto load = std::make_shared<DatasetLoad>();
  load->job.id = next_job_id();
  load->job.client = id;
  load->job.kind = "loading";
  const auto slash = open.path().find_last_of('/');
  const std::string file = slash == std::string::npos ? open.path() : open.path().substr(slash + 1);
  load->job.title = "Opening " + (file.empty() ? open.path() : file);
  load->job.request_seq = seq;
  load->job.cancellable = true;
  // Reports come on the reading thread, at most 10 a second; each is posted to the strand, where
  // it is dropped once the load has ended (or was cancelled) so a bar never moves after its end.
  load->progress = std::make_shared<io::ReadProgress>(
      [weak = weak_from_this(), job_id = load->job.id](double fraction) {
        auto self = weak.lock();
        if (!self) return;
        asio::post(self->strand_, [self, job_id, fraction] {
          const auto& current = self->dataset_load_;
          if (self->closed_ || !current || current->job.id != job_id || current->progress->cancelled()) return;
          self->broadcast_job_progress(current->job, fraction, "reading", JobState::kRunning);
        });
      },
      std::chrono::milliseconds(100));
  const bool queued = services_.catalog->open_async(
      open.path(),
      [weak = weak_from_this(), id, seq, load](core::Result<SessionDataset> opened) {
        auto self = weak.lock();
        if (!self) return;
        asio::post(self->strand_, [self, id, seq, load, opened = std::move(opened)]() mutable {
          if (self->dataset_load_ == load) self->dataset_load_.reset();
          // A cancel that reached the strand first wins even over a read that completed: the
          // result is dropped and the open dataset and scene stay as they were.
          if (load->progress->cancelled()) {
            self->dataset_open_in_flight_ = false;
            log(LogLevel::kInfo, "session", "dataset open cancelled", {{"session", self->id_}});
            // The bar stays where the read stopped.
            if (!self->closed_) {
              self->broadcast_job_progress(load->job, load->progress->fraction(), "cancelled", JobState::kCancelled);
            }
            return;
          }
          const bool ok = opened.ok();
          const std::string why = ok ? std::string() : opened.error().message;
          self->on_dataset_opened(id, seq, std::move(opened));
          if (!self->closed_) {
            self->broadcast_job_progress(load->job, ok ? 1.0 : 0.0, why, ok ? JobState::kDone : JobState::kFailed);
          }
        });
      },
      load->progress);
  if (!queued) {
    return send_error(client, core::make_error(core::ErrorCode::kResourceExhausted, "the server is busy; open again shortly"),
                      seq);
  }
  dataset_open_in_flight_ = true;
  dataset_load_ = load;
  broadcast_job_progress(load->job, 0.0, "reading", JobState::kRunning);
}

bool Session::cancel_dataset_load(ClientState& client, std::uint64_t seq, std::uint64_t job_id) {
  if (!dataset_load_ || dataset_load_->job.id != job_id) return false;
  // A load replaces everyone's scene, so anyone who may change the scene may stop it.
  if (!may_change_scene(client.role)) {
    send_error(client, core::make_error(core::ErrorCode::kPermissionDenied, "viewers cannot cancel loading"), seq);
    return true;
  }
  // The reading thread stops at its next plane or chunk; its completion reports the cancel.
  dataset_load_->progress->cancel();
  return true;
}

void Session::stop_dataset_load() {
  if (dataset_load_) dataset_load_->progress->cancel();
}

void Session::on_dataset_opened(ClientId requester, std::uint64_t seq, core::Result<SessionDataset> opened) {
  dataset_open_in_flight_ = false;
  if (closed_) return;
  if (!opened) {
    log(LogLevel::kInfo, "session", "dataset open refused", {{"session", id_}, {"detail", opened.error().message}});
    if (ClientState* client = find_client(requester); client != nullptr) send_error(*client, opened.error(), seq);
    return;
  }
  reset_labels();  // label sets belong to the old data
  // So do derived channels (issue #6): their stored copies go, and the new data has none.
  if (services_.masks != nullptr && dataset_.timepoint) {
    for (int k = dataset_channels_; k < static_cast<int>(dataset_.timepoint->channels.size()); ++k) {
      services_.masks->save_channel(id_, k, nullptr, {});
    }
  }
  dataset_ = std::move(*opened);
  forget_series_recipes();  // a time series' derived channels too
  dataset_channels_ = static_cast<int>(dataset_.timepoint ? dataset_.timepoint->channels.size() : 0);
  dataset_generation_++;
  wanted_timepoint_.reset();
  wanted_by_ = 0;
  playback_timer_.cancel();
  playback_timer_armed_ = false;
  // A fresh scene for the new data (default channel parameters, framing camera); the revision
  // keeps counting, and the playback rate and loop setting carry over (paused).
  core::Scene scene = render::make_default_scene(dataset_.dataset->info(), static_cast<double>(width_) / height_);
  scene.revision = scene_.revision + 1;
  scene.timepoint = dataset_.timepoint ? dataset_.timepoint->index : 0;
  scene.playback = scene_.playback;
  scene.playback.playing = false;
  scene_ = std::move(scene);
  version_++;
  log(LogLevel::kInfo, "session", "dataset opened", {{"session", id_}, {"dataset", dataset_.name}});
  broadcast_scene_to_all(true);
  schedule_save();
  request_render();
}

}  // namespace fluocast::session
