// The web workbench's server side (issue #7): per-channel histograms of the shown timepoint, the
// value probe, lossless stills and movie exports with progress and cancel. Member functions of
// Session: they run on its strand; the CPU work (histograms, probes, PNG and movie encoding,
// timepoint reads) runs on the worker pool and posts its results back. Renders go through the
// render thread under two extra keys per session (still, movie), so the round-robin render queue
// serves them between every session's interactive frames and a movie never has more than one
// frame waiting.
#include <algorithm>
#include <cmath>
#include <deque>
#include <filesystem>
#include <functional>
#include <numbers>
#include <tuple>
#include <utility>

#include <boost/asio/post.hpp>
#include <glm/gtc/quaternion.hpp>

#include "core/histogram.hpp"
#include "io/io_thread_pool.hpp"
#include "render/probe.hpp"
#include "session/download_store.hpp"
#include "session/job_table.hpp"
#include "session/log.hpp"
#include "session/session.hpp"
#include "session/wire_format.hpp"
#include "stream/movie_writer.hpp"
#include "stream/png_encoder.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;
namespace asio = boost::asio;

namespace {

// Render keys: a session's shared view is render_key_ (counted from 1), an independent view is
// bit 63 | client id (session_control.cpp). Stills and movie frames take bits 61 and 60, so no
// two of them ever share a key (a shared key would let one job replace the other's pending job).
constexpr std::uint64_t kStillKeyBit = 1ull << 61;
constexpr std::uint64_t kMovieKeyBit = 1ull << 60;
constexpr std::size_t kCachedHistograms = 8;
constexpr std::uint32_t kMaxMovieFrames = 3600;

core::Error invalid(std::string message) { return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message)); }

using Histograms = std::vector<core::ChannelHistogram>;

// Requested size capped to `cap` per side, aspect kept.
std::pair<int, int> capped_size(std::uint32_t width, std::uint32_t height, int cap) {
  const double shrink = std::min({1.0, static_cast<double>(cap) / width, static_cast<double>(cap) / height});
  return {std::max(1, static_cast<int>(std::lround(width * shrink))), std::max(1, static_cast<int>(std::lround(height * shrink)))};
}

std::string time_stamp() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y%m%d-%H%M%S", &utc);
  return buffer;
}

// The scene `client` looks at: the shared one, with the client's own camera while it looks
// around independently (SetFollow), so its probes, stills and movies match the frames it is shown.
// (A template: Session::ClientState is private, its type is deduced here.)
// Looking around independently is one view (view 0's settings), as IndependentView draws it.
template <typename Client>
core::Scene scene_seen_by(const core::Scene& shared, const Client& client) {
  core::Scene scene = shared;
  if (client.own_view) {
    scene.view.camera = client.own_view->camera();
    scene.layout = core::ViewLayout::kSingle;
    scene.extra_views.clear();
  }
  return scene;
}

// View `index` of a multi-view scene drawn alone (probes, single-view stills and movies).
core::Scene only_view(core::Scene scene, int index) {
  if (index > 0) scene.view = std::move(scene.extra_views[static_cast<std::size_t>(index - 1)]);
  scene.layout = core::ViewLayout::kSingle;
  scene.extra_views.clear();
  return scene;
}

core::Error no_such_view(std::uint32_t view_id, const core::Scene& scene) {
  return core::make_error(core::ErrorCode::kNotFound, "no view " + std::to_string(view_id) + ": the layout has " +
                                                          std::to_string(core::view_count(scene.layout)) + " view(s)");
}

stream::ImageView view_of(const render::RenderedImage& image) {
  return stream::ImageView{image.width, image.height, image.bottom_up, image.rgba};
}

}  // namespace

struct Session::MovieJob {
  JobEntry job;
  v1::ExportMovie request;
  core::Scene base;  // the scene when the export started
  std::shared_ptr<const core::Timepoint> shown;  // rotation movies: the timepoint shown at the start
  int width = 0;
  int height = 0;
  int frames = 0;
  int next_frame = 0;
  std::filesystem::path path;
  std::unique_ptr<stream::MovieWriter> writer;  // touched by one step at a time (steps are sequential)
  bool published = false;

  ~MovieJob() {
    writer.reset();  // stops an ffmpeg child before its file goes
    if (!published && !path.empty()) {
      std::error_code ec;
      std::filesystem::remove(path, ec);
    }
  }
  bool cancelled() const { return job.cancelled->load(); }
};

struct Session::Workbench {
  // Histograms of the shown timepoint, cached per timepoint (bounded, oldest out).
  struct Cached {
    std::weak_ptr<const core::Timepoint> timepoint;
    const core::Timepoint* key = nullptr;
    std::shared_ptr<const Histograms> histograms;
  };
  std::weak_ptr<const core::Timepoint> shown;
  const core::Timepoint* shown_key = nullptr;
  std::deque<Cached> cache;
  bool histogram_in_flight = false;

  struct PendingProbe {
    ClientId client = 0;
    std::uint64_t seq = 0;
    double x = 0.0;
    double y = 0.0;
    std::uint32_t view_id = 0;  // x, y lie in this view's tile
  };
  std::vector<PendingProbe> probes;  // at most one per client: the newest position wins
  bool probe_in_flight = false;

  bool still_in_flight = false;
  JobTable jobs;
  std::shared_ptr<MovieJob> movie;

  std::shared_ptr<const Histograms> cached(const core::Timepoint* key) const {
    for (const auto& c : cache) {
      if (c.key == key && !c.timepoint.expired()) return c.histograms;
    }
    return nullptr;
  }
};

std::shared_ptr<Session::Workbench> Session::make_workbench() { return std::make_shared<Workbench>(); }

void Session::run_off_strand(std::function<void()> task) {
  if (services_.workers != nullptr && services_.workers->try_post(task)) return;
  // No pool, or its queue is full: the io threads (never the strand or the render thread).
  asio::post(strand_.get_inner_executor(), std::move(task));
}

// ---- dispatch ----

void Session::handle_workbench(ClientState& client, std::uint64_t seq, const v1::ClientMessage& message) {
  switch (message.msg_case()) {
    case v1::ClientMessage::kProbe: return handle_probe(client, seq, message.probe());
    case v1::ClientMessage::kRequestStill: return handle_request_still(client, seq, message.request_still());
    case v1::ClientMessage::kExportMovie: return handle_export_movie(client, seq, message.export_movie());
    default: return;
  }
}

bool Session::cancel_workbench_job(ClientState& client, std::uint64_t seq, std::uint64_t job_id) {
  if (workbench_->jobs.find(job_id) == nullptr) return false;
  // The client that started it or the owner (a viewer may cancel its own export).
  auto s = workbench_->jobs.cancel(job_id, client.id, client.role == Role::kOwner);
  if (!s) send_error(client, s.error(), seq);
  return true;
}

void Session::broadcast_job_progress(const JobEntry& job, double fraction, const std::string& message, JobState state) {
  const OutboundMessage progress = job_progress_message(job, fraction, message, state);
  for (auto& c : clients_) send_control(c, progress);  // JobProgress goes to every client, in order
}

void Session::forget_workbench_client(ClientId id) {
  workbench_->jobs.cancel_all_of(id);
  std::erase_if(workbench_->probes, [id](const Workbench::PendingProbe& p) { return p.client == id; });
}

void Session::close_workbench() {
  workbench_->jobs.cancel_all();
  workbench_->probes.clear();
  workbench_->movie.reset();
  if (services_.renderer != nullptr) {
    services_.renderer->forget(render_key_ | kStillKeyBit);
    services_.renderer->forget(render_key_ | kMovieKeyBit);
  }
}

// ---- histograms ----

namespace {
OutboundMessage histogram_message(const core::ChannelHistogram& h, std::uint32_t channel, std::uint32_t timepoint) {
  v1::ServerMessage out;
  auto* m = out.mutable_histogram();
  m->set_channel_index(channel);
  m->set_timepoint(timepoint);
  m->mutable_counts()->Reserve(core::kHistogramBins);
  for (std::uint64_t c : h.counts) m->add_counts(c);
  m->set_data_min(h.data_min);
  m->set_data_max(h.data_max);
  m->set_voxels(h.voxels);
  return control_message(out);
}
}  // namespace

void Session::send_histograms(ClientState* only) {
  auto shown = workbench_->shown.lock();
  if (!shown) return;
  auto histograms = workbench_->cached(shown.get());
  if (!histograms) return;
  for (std::size_t c = 0; c < histograms->size(); ++c) {
    const OutboundMessage message = histogram_message((*histograms)[c], static_cast<std::uint32_t>(c),
                                                      static_cast<std::uint32_t>(std::max(shown->index, 0)));
    if (only != nullptr) {
      send_control(*only, message);
    } else {
      for (auto& client : clients_) send_control(client, message);
    }
  }
}

void Session::note_shown_timepoint(const std::shared_ptr<const core::Timepoint>& timepoint) {
  Workbench& wb = *workbench_;
  if (!timepoint || (timepoint.get() == wb.shown_key && !wb.shown.expired())) return;
  wb.shown = timepoint;
  wb.shown_key = timepoint.get();
  if (wb.cached(timepoint.get())) return send_histograms(nullptr);
  if (wb.histogram_in_flight) return;  // its completion notices the newer timepoint
  wb.histogram_in_flight = true;
  run_off_strand([weak = weak_from_this(), timepoint] {
    auto histograms = std::make_shared<Histograms>();
    for (const auto& volume : timepoint->channels) histograms->push_back(core::compute_histogram(*volume));
    auto self = weak.lock();
    if (!self) return;
    asio::post(self->strand_, [self, timepoint, histograms = std::shared_ptr<const Histograms>(std::move(histograms))] {
      Workbench& wb = *self->workbench_;
      wb.histogram_in_flight = false;
      if (self->closed_) return;
      if (wb.cache.size() >= kCachedHistograms) wb.cache.pop_front();
      wb.cache.push_back({timepoint, timepoint.get(), histograms});
      auto shown = wb.shown.lock();
      if (shown == timepoint) {
        self->send_histograms(nullptr);
      } else if (shown) {
        wb.shown_key = nullptr;  // the timepoint changed meanwhile: compute that one now
        self->note_shown_timepoint(shown);
      }
    });
  });
}

// ---- probe ----

void Session::handle_probe(ClientState& client, std::uint64_t seq, const v1::Probe& probe) {
  if (probe.view_id() >= static_cast<std::uint32_t>(core::view_count(scene_seen_by(scene_, client).layout))) {
    return send_error(client, no_such_view(probe.view_id(), scene_seen_by(scene_, client)), seq);
  }
  if (!(probe.x() >= 0.0f && probe.x() <= 1.0f && probe.y() >= 0.0f && probe.y() <= 1.0f)) {
    return send_error(client, invalid("probe position must lie in [0, 1]"), seq);
  }
  auto& probes = workbench_->probes;
  auto it = std::find_if(probes.begin(), probes.end(), [&](const auto& p) { return p.client == client.id; });
  const Workbench::PendingProbe pending{client.id, seq, probe.x(), probe.y(), probe.view_id()};
  if (it != probes.end()) {
    *it = pending;
  } else {
    probes.push_back(pending);
  }
  pump_probes();
}

void Session::pump_probes() {
  Workbench& wb = *workbench_;
  if (wb.probe_in_flight || wb.probes.empty() || closed_) return;
  const Workbench::PendingProbe probe = wb.probes.front();
  wb.probes.erase(wb.probes.begin());
  std::shared_ptr<const core::Timepoint> timepoint = wb.shown.lock();
  if (!timepoint) timepoint = dataset_.timepoint;
  if (!timepoint) {
    if (ClientState* c = find_client(probe.client)) send_error(*c, core::make_error(core::ErrorCode::kNotFound, "no data is shown"), probe.seq);
    return pump_probes();
  }
  core::Scene scene = scene_;
  int width = width_;
  int height = height_;
  if (const ClientState* asking = find_client(probe.client); asking != nullptr) {
    scene = scene_seen_by(scene_, *asking);
    // An independent view is drawn at the client's own viewport (its aspect maps x, y to rays).
    if (asking->own_view && asking->viewport) std::tie(width, height) = *asking->viewport;
  }
  // Multi-view layouts: x, y lie in the probed view's tile, whose aspect maps them to rays. The
  // layout may have changed since the probe was asked: then there is no such view any more.
  const int view_index = static_cast<int>(probe.view_id);
  if (view_index >= core::view_count(scene.layout)) {
    if (ClientState* c = find_client(probe.client)) send_error(*c, no_such_view(probe.view_id, scene), probe.seq);
    return pump_probes();
  }
  const core::ViewTile tile = core::view_tile(scene.layout, view_index, width, height);
  width = std::max(1, tile.width);
  height = std::max(1, tile.height);
  scene = only_view(std::move(scene), view_index);
  wb.probe_in_flight = true;
  run_off_strand([weak = weak_from_this(), probe, timepoint, scene = std::move(scene), width, height] {
    auto outcome = render::probe_view(*timepoint, scene, width, height, probe.x, probe.y);
    auto self = weak.lock();
    if (!self) return;
    asio::post(self->strand_, [self, probe, outcome = std::move(outcome)] {
      self->workbench_->probe_in_flight = false;
      if (ClientState* client = self->find_client(probe.client); client != nullptr && !self->closed_) {
        if (!outcome) {
          self->send_error(*client, outcome.error(), probe.seq);
        } else {
          v1::ServerMessage out;
          auto* r = out.mutable_probe_result();
          r->set_view_id(probe.view_id);
          r->set_x(static_cast<float>(probe.x));
          r->set_y(static_cast<float>(probe.y));
          r->set_hit(outcome->hit);
          r->mutable_position_um()->set_x(outcome->position.x);
          r->mutable_position_um()->set_y(outcome->position.y);
          r->mutable_position_um()->set_z(outcome->position.z);
          r->set_voxel_x(static_cast<std::uint32_t>(outcome->voxel.x));
          r->set_voxel_y(static_cast<std::uint32_t>(outcome->voxel.y));
          r->set_voxel_z(static_cast<std::uint32_t>(outcome->voxel.z));
          r->set_request_seq(probe.seq);
          for (std::size_t c = 0; c < outcome->channels.size(); ++c) {
            const auto& ch = outcome->channels[c];
            auto* v = r->add_values();
            v->set_channel_index(static_cast<std::uint32_t>(c));
            v->set_hit(ch.hit);
            v->set_value(ch.x);
            v->set_raw(ch.raw);
            v->set_opacity(ch.t);
            v->mutable_position_um()->set_x(ch.position.x);
            v->mutable_position_um()->set_y(ch.position.y);
            v->mutable_position_um()->set_z(ch.position.z);
          }
          self->send_control(*client, control_message(out));
        }
      }
      self->pump_probes();
    });
  });
}

// ---- stills ----

void Session::handle_request_still(ClientState& client, std::uint64_t seq, const v1::RequestStill& request) {
  core::Scene seen = scene_seen_by(scene_, client);
  if (request.view_id() >= static_cast<std::uint32_t>(core::view_count(seen.layout))) {
    return send_error(client, no_such_view(request.view_id(), seen), seq);
  }
  if (request.format() != v1::IMAGE_FORMAT_UNSPECIFIED && request.format() != v1::IMAGE_FORMAT_PNG) {
    return send_error(client, core::make_error(core::ErrorCode::kUnsupported, "stills are PNG only"), seq);
  }
  const auto max = static_cast<std::uint32_t>(options_.max_viewport);
  if (request.width() == 0 || request.height() == 0 || request.width() > max || request.height() > max) {
    return send_error(client, invalid("still size must be between 1 and " + std::to_string(max) + " pixels per side"), seq);
  }
  if (services_.downloads == nullptr || services_.renderer == nullptr) {
    return send_error(client, core::make_error(core::ErrorCode::kUnsupported, "this server does not offer downloads"), seq);
  }
  std::shared_ptr<const core::Timepoint> timepoint = workbench_->shown.lock();
  if (!timepoint) timepoint = dataset_.timepoint;
  if (!timepoint) return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no data is shown"), seq);
  if (workbench_->still_in_flight) {
    return send_error(client, core::make_error(core::ErrorCode::kResourceExhausted, "a still is already being rendered"), seq);
  }
  const auto [width, height] = capped_size(request.width(), request.height(), options_.max_still_size);
  workbench_->still_in_flight = true;
  const ClientId client_id = client.id;
  render::RenderJob job;
  job.timepoint = timepoint;
  // Full sampling: the still tier's settings. The layout as seen, or one of its views alone.
  job.scene = request.single_view() ? only_view(std::move(seen), static_cast<int>(request.view_id())) : std::move(seen);
  job.width = width;
  job.height = height;
  job.overlay_key = render_key_;  // the session's selection tints and label overlays
  job.on_done = [weak = weak_from_this(), client_id, seq](core::Result<std::shared_ptr<const render::RenderedImage>> image) {
    auto self = weak.lock();
    if (!self) return;
    // Off the render thread at once: PNG encoding takes a while.
    self->run_off_strand([self, client_id, seq, image = std::move(image)] {
      core::Result<std::string> token = image ? core::Result<std::string>(std::string()) : core::Result<std::string>(image.error());
      std::string file_name = "fluocast-" + time_stamp() + ".png";
      std::uint64_t bytes = 0;
      int width = 0;
      int height = 0;
      if (image) {
        width = (*image)->width;
        height = (*image)->height;
        auto png = stream::encode_png(view_of(**image));
        if (!png) {
          token = png.error();
        } else {
          bytes = png->size();
          const auto path = self->services_.downloads->scratch_path("png");
          std::FILE* f = std::fopen(path.c_str(), "wb");
          const bool written = f != nullptr && std::fwrite(png->data(), 1, png->size(), f) == png->size();
          if (f != nullptr && std::fclose(f) != 0) token = core::make_error(core::ErrorCode::kIo, "cannot write the still");
          if (!written) {
            std::error_code ec;
            std::filesystem::remove(path, ec);
            token = core::make_error(core::ErrorCode::kIo, "cannot write the still");
          } else if (token) {
            token = self->services_.downloads->publish(path, file_name, "image/png");
          }
        }
      }
      asio::post(self->strand_, [self, client_id, seq, token = std::move(token), file_name, bytes, width, height] {
        self->workbench_->still_in_flight = false;
        ClientState* client = self->find_client(client_id);
        if (client == nullptr || self->closed_) {
          if (token) self->services_.downloads->discard(*token);
          return;
        }
        if (!token) {
          log(LogLevel::kWarning, "session", "still failed", {{"session", self->id_}, {"detail", token.error().message}});
          return self->send_error(*client, token.error(), seq);
        }
        v1::ServerMessage out;
        auto* still = out.mutable_still();
        still->set_request_seq(seq);
        still->set_width(static_cast<std::uint32_t>(width));
        still->set_height(static_cast<std::uint32_t>(height));
        still->set_download_url("/api/downloads/" + *token);
        still->set_file_name(file_name);
        still->set_bytes(bytes);
        self->send_control(*client, control_message(out));
      });
    });
  };
  services_.renderer->submit(render_key_ | kStillKeyBit, std::move(job));
}

// ---- movies ----

void Session::handle_export_movie(ClientState& client, std::uint64_t seq, const v1::ExportMovie& request) {
  if (request.kind() != v1::MOVIE_KIND_ROTATION && request.kind() != v1::MOVIE_KIND_TIME) {
    return send_error(client, invalid("movie kind must be rotation or time"), seq);
  }
  if (request.frames() == 0 || request.frames() > kMaxMovieFrames) {
    return send_error(client, invalid("movie frames must be between 1 and " + std::to_string(kMaxMovieFrames)), seq);
  }
  if (!(request.fps() >= 1.0f && request.fps() <= 120.0f)) return send_error(client, invalid("movie fps must be between 1 and 120"), seq);
  if (request.kind() == v1::MOVIE_KIND_ROTATION && !(std::isfinite(request.degrees()) && std::abs(request.degrees()) <= 36000.0f)) {
    return send_error(client, invalid("rotation degrees out of range"), seq);
  }
  if (!v1::MovieAxis_IsValid(request.axis()) || !v1::MovieFormat_IsValid(request.format())) {
    return send_error(client, invalid("unknown movie axis or format"), seq);
  }
  const auto max = static_cast<std::uint32_t>(options_.max_viewport);
  if (request.width() == 0 || request.height() == 0 || request.width() > max || request.height() > max) {
    return send_error(client, invalid("movie size must be between 1 and " + std::to_string(max) + " pixels per side"), seq);
  }
  const int timepoints = dataset_.dataset->info().timepoint_count;
  if (request.kind() == v1::MOVIE_KIND_TIME) {
    const std::uint32_t last = request.last_timepoint() == 0 ? static_cast<std::uint32_t>(std::max(timepoints - 1, 0))
                                                            : request.last_timepoint();
    if (static_cast<int>(request.first_timepoint()) >= timepoints || static_cast<int>(last) >= timepoints ||
        request.first_timepoint() > last) {
      return send_error(client, invalid("movie timepoints out of range"), seq);
    }
  }
  if (request.format() == v1::MOVIE_FORMAT_MP4 && services_.ffmpeg.empty()) {
    return send_error(client, core::make_error(core::ErrorCode::kUnsupported, "this server has no ffmpeg: export a zip of PNGs"), seq);
  }
  if (services_.downloads == nullptr || services_.renderer == nullptr) {
    return send_error(client, core::make_error(core::ErrorCode::kUnsupported, "this server does not offer downloads"), seq);
  }
  if (workbench_->movie) {
    return send_error(client, core::make_error(core::ErrorCode::kResourceExhausted, "a movie is already being exported in this session"), seq);
  }
  core::Scene seen = scene_seen_by(scene_, client);
  if (request.view_id() >= static_cast<std::uint32_t>(core::view_count(seen.layout))) {
    return send_error(client, no_such_view(request.view_id(), seen), seq);
  }
  std::shared_ptr<const core::Timepoint> shown = workbench_->shown.lock();
  if (!shown) shown = dataset_.timepoint;
  if (!shown) return send_error(client, core::make_error(core::ErrorCode::kNotFound, "no data is shown"), seq);
  auto entry = workbench_->jobs.start(client.id, "movie", seq);
  if (!entry) return send_error(client, entry.error(), seq);

  auto movie = std::make_shared<MovieJob>();
  movie->job = *entry;
  movie->job.title = std::string(request.kind() == v1::MOVIE_KIND_TIME ? "Time movie" : "Rotation movie") + ", " +
                     std::to_string(request.frames()) + " frames";
  movie->request = request;
  if (movie->request.last_timepoint() == 0) movie->request.set_last_timepoint(static_cast<std::uint32_t>(std::max(timepoints - 1, 0)));
  if (movie->request.kind() == v1::MOVIE_KIND_ROTATION && request.degrees() == 0.0f) movie->request.set_degrees(360.0f);
  movie->base = request.single_view() ? only_view(std::move(seen), static_cast<int>(request.view_id())) : std::move(seen);
  movie->shown = shown;
  std::tie(movie->width, movie->height) = capped_size(request.width(), request.height(), options_.max_still_size);
  movie->frames = static_cast<int>(request.frames());
  const bool mp4 = !services_.ffmpeg.empty() && request.format() != v1::MOVIE_FORMAT_ZIP;
  movie->path = services_.downloads->scratch_path(mp4 ? "mp4" : "zip");
  const stream::MovieSpec spec{movie->width, movie->height, request.fps(), movie->frames};
  auto writer = mp4 ? stream::open_ffmpeg_movie(services_.ffmpeg, movie->path, spec) : stream::open_zip_movie(movie->path, spec);
  if (!writer) {
    workbench_->jobs.finish(movie->job.id);
    return send_error(client, writer.error(), seq);
  }
  movie->writer = std::move(*writer);
  workbench_->movie = movie;
  broadcast_job_progress(movie->job, 0.0, "starting", JobState::kRunning);
  log(LogLevel::kInfo, "session", "movie export started",
      {{"session", id_}, {"frames", std::to_string(movie->frames)}, {"format", mp4 ? "mp4" : "zip"}});
  movie_step();
}

namespace {

core::Scene movie_frame_scene(const core::Scene& base, const v1::ExportMovie& request, int frames, int frame) {
  core::Scene scene = base;
  if (request.kind() == v1::MOVIE_KIND_ROTATION) {
    // Evenly spaced, endpoint excluded: a 360° movie loops without a repeated frame.
    // A tiled layout turns every view's camera, each about its own up axis (or the world axis).
    const double angle = glm::radians(static_cast<double>(request.degrees())) * frame / frames;
    for (int v = 0; v < core::view_count(scene.layout); ++v) {
      core::Camera& camera = core::view_params(scene, v).camera;
      glm::dvec3 axis = camera.up();
      switch (request.axis()) {
        case v1::MOVIE_AXIS_X: axis = {1, 0, 0}; break;
        case v1::MOVIE_AXIS_Y: axis = {0, 1, 0}; break;
        case v1::MOVIE_AXIS_Z: axis = {0, 0, 1}; break;
        default: break;
      }
      camera.orientation = glm::normalize(glm::angleAxis(angle, axis) * camera.orientation);
    }
  } else {
    const int first = static_cast<int>(request.first_timepoint());
    const int last = static_cast<int>(request.last_timepoint());
    scene.timepoint = frames <= 1 ? first
                                  : first + static_cast<int>(std::lround(static_cast<double>(last - first) * frame / (frames - 1)));
  }
  return scene;
}

}  // namespace

void Session::movie_step() {
  std::shared_ptr<MovieJob> movie = workbench_->movie;
  if (!movie || closed_) return;
  ClientState* client = find_client(movie->job.client);
  auto end = [&](JobState state, const std::string& message) {
    broadcast_job_progress(movie->job, state == JobState::kDone ? 1.0 : 0.0, message, state);
    workbench_->jobs.finish(movie->job.id);
    workbench_->movie.reset();
    log(LogLevel::kInfo, "session", "movie export ended", {{"session", id_}, {"result", message}});
  };
  if (movie->cancelled() || client == nullptr) return end(JobState::kCancelled, "cancelled");
  if (movie->next_frame < movie->frames) {
    const int frame = movie->next_frame;
    core::Scene scene = movie_frame_scene(movie->base, movie->request, movie->frames, frame);
    auto submit = [weak = weak_from_this(), movie, scene](std::shared_ptr<const core::Timepoint> timepoint) {
      auto self = weak.lock();
      if (!self) return;
      render::RenderJob job;
      job.timepoint = std::move(timepoint);
      job.scene = scene;
      job.width = movie->width;
      job.height = movie->height;
      job.overlay_key = self->render_key_;  // the session's selection tints and label overlays
      job.on_done = [weak, movie](core::Result<std::shared_ptr<const render::RenderedImage>> image) {
        auto self = weak.lock();
        if (!self) return;
        self->run_off_strand([weak, movie, image = std::move(image)] {
          core::Status added = image ? core::Status{} : core::Status(image.error());
          if (image && !movie->cancelled()) added = movie->writer->add_frame(view_of(**image));
          auto self = weak.lock();
          if (!self) return;
          asio::post(self->strand_, [self, movie, added] { self->movie_frame_done(movie, added); });
        });
      };
      self->services_.renderer->submit(self->render_key_ | kMovieKeyBit, std::move(job));
    };
    if (movie->request.kind() == v1::MOVIE_KIND_ROTATION) {
      submit(movie->shown);
    } else {
      // Reading a timepoint may touch the disk: on the worker, then back through the strand.
      run_off_strand([weak = weak_from_this(), movie, t = scene.timepoint, submit] {
        auto self = weak.lock();
        if (!self) return;
        auto timepoint = self->dataset_.dataset->timepoint(t);
        asio::post(self->strand_, [self, movie, timepoint = std::move(timepoint), submit] {
          if (self->workbench_->movie != movie || self->closed_) return;
          if (!timepoint) return self->movie_frame_done(movie, timepoint.error());
          submit(*timepoint);
        });
      });
    }
    return;
  }
  // All frames are in: finish the file off the strand, then publish it.
  run_off_strand([weak = weak_from_this(), movie] {
    core::Status finished = movie->cancelled() ? core::Status(core::make_error(core::ErrorCode::kCancelled, "cancelled"))
                                               : movie->writer->finish();
    auto self = weak.lock();
    if (!self) return;
    core::Result<std::string> token = finished ? core::Result<std::string>(std::string()) : core::Result<std::string>(finished.error());
    const std::string extension(movie->writer->extension());
    const std::string file_name = "fluocast-movie-" + time_stamp() + "." + extension;
    std::uint64_t bytes = 0;
    if (finished) {
      std::error_code ec;
      bytes = std::filesystem::file_size(movie->path, ec);
      token = self->services_.downloads->publish(movie->path, file_name, std::string(movie->writer->content_type()));
      movie->published = true;  // the store owns the file now (or removed it on failure)
    }
    asio::post(self->strand_, [self, movie, token = std::move(token), file_name, extension, bytes] {
      if (self->workbench_->movie != movie) {
        if (token) self->services_.downloads->discard(*token);
        return;
      }
      ClientState* client = self->find_client(movie->job.client);
      auto end = [&](JobState state, const std::string& message) {
        self->broadcast_job_progress(movie->job, state == JobState::kDone ? 1.0 : 0.0, message, state);
        self->workbench_->jobs.finish(movie->job.id);
        self->workbench_->movie.reset();
      };
      if (client == nullptr || self->closed_) {
        if (token) self->services_.downloads->discard(*token);
        return end(JobState::kCancelled, "cancelled");
      }
      if (!token) {
        if (token.error().code == core::ErrorCode::kCancelled) return end(JobState::kCancelled, "cancelled");
        self->send_error(*client, token.error(), movie->job.request_seq);
        return end(JobState::kFailed, token.error().message);
      }
      v1::ServerMessage out;
      auto* ready = out.mutable_movie_ready();
      ready->set_job_id(movie->job.id);
      ready->set_download_url("/api/downloads/" + *token);
      ready->set_file_name(file_name);
      ready->set_format(extension);
      ready->set_frames(static_cast<std::uint32_t>(movie->frames));
      ready->set_bytes(bytes);
      ready->set_request_seq(movie->job.request_seq);
      self->send_control(*client, control_message(out));
      end(JobState::kDone, "ready");
      log(LogLevel::kInfo, "session", "movie export finished", {{"session", self->id_}, {"bytes", std::to_string(bytes)}});
    });
  });
}

void Session::movie_frame_done(const std::shared_ptr<MovieJob>& movie, core::Status added) {
  if (workbench_->movie != movie || closed_) return;
  ClientState* client = find_client(movie->job.client);
  if (!added && !movie->cancelled()) {
    if (client != nullptr) send_error(*client, added.error(), movie->job.request_seq);
    broadcast_job_progress(movie->job, 0.0, added.error().message, JobState::kFailed);
    log(LogLevel::kWarning, "session", "movie export failed", {{"session", id_}, {"detail", added.error().message}});
    workbench_->jobs.finish(movie->job.id);
    workbench_->movie.reset();
    return;
  }
  if (!movie->cancelled()) {
    movie->next_frame++;
    if (movie->next_frame < movie->frames) {
      broadcast_job_progress(movie->job, static_cast<double>(movie->next_frame) / movie->frames,
                             "frame " + std::to_string(movie->next_frame) + " of " + std::to_string(movie->frames),
                             JobState::kRunning);
    }
  }
  movie_step();
}

}  // namespace fluocast::session
