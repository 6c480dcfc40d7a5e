#pragma once
// One shared viewing session: a Scene, its clients and their roles, and the frame loop
// (DESIGN.md "Frame flow"). Every public method posts onto the session's strand, so scene state
// needs no lock; the render thread and the encoder pool hand results back by posting too.
//
// Frame loop, per session:
//   input (camera / params / viewport) -> validate -> apply -> version++ -> request_render()
//   request_render: at most one render in flight; it always draws the newest state, so camera
//     messages that arrive meanwhile coalesce (latest wins).
//   render done -> at most one encode in flight (+ one pending, latest wins) on the EncoderPool
//   encode done -> identical bytes are dropped -> fan out: each client has at most
//     `max_unacked_frames` in flight; beyond that it keeps only the newest frame, sent on ack.
//   Tiers: input switches to the interactive tier (resolution scaled to the frame budget); after
//     `still_delay` without input the still tier renders at full size and high quality.
#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>

#include "core/dataset.hpp"
#include "core/scene.hpp"
#include "fluocast/v1/fluocast.pb.h"
#include "io/dataset_store.hpp"
#include "render/render_thread.hpp"
#include "session/derived_channel.hpp"
#include "session/label_state.hpp"
#include "session/independent_view.hpp"
#include "session/metrics.hpp"
#include "session/job_table.hpp"
#include "session/outbound_message.hpp"
#include "session/session_store.hpp"
#include "session/wire_format.hpp"
#include "stream/encoder_pool.hpp"
#include "stream/frame_deduplicator.hpp"
#include "stream/quality_controller.hpp"

namespace fluocast::segment {
struct SelectionOutcome;
}

namespace fluocast::io {
class IoThreadPool;
}

namespace fluocast::session {

class DownloadStore;

using ClientId = std::uint64_t;
class DatasetCatalog;

enum class Role : std::uint8_t { kOwner, kController, kViewer };
const char* role_name(Role role);
fluocast::v1::Role role_to_proto(Role role);
inline bool may_change_scene(Role role) { return role != Role::kViewer; }

struct SessionTokens {
  std::string owner;
  std::string controller;
  std::string viewer;
};

struct SessionOptions {
  int max_unacked_frames = 2;
  int max_render_size = 4096;  // larger viewports are scaled down (aspect kept)
  int max_viewport = 16384;    // larger declared sizes are rejected as invalid
  int default_width = 512;
  int default_height = 512;
  std::size_t max_clients = 64;
  stream::QualitySettings quality;
  // With a store: the scene is saved this long after the first unsaved change (a long drag
  // does not postpone it), and at close. A crash loses at most this interval.
  std::chrono::milliseconds save_delay{250};
  // Timepoints read ahead of playback (0: none, each is read when it is due).
  int prefetch_timepoints = 4;
  // Clients looking around on their own camera (each costs its own renders); beyond this
  // SetFollow{independent} gets resource_exhausted.
  std::size_t max_independent_views = 4;
  // Paint selection: masks are saved this long after a stroke (strokes in a burst write once),
  // and at close; at most this many selection jobs (strokes, undo, ...) queued per session.
  std::chrono::milliseconds mask_save_delay{500};
  std::size_t max_selection_jobs = 16;
  int max_still_size = 4096;  // stills and movie frames, per side (larger requests shrink, aspect kept)
  // Timepoints of a time series completed by their derived channels, kept for scrubbing back:
  // at most this many bytes of derived channels (the shown timepoint aside).
  std::size_t derived_timepoint_cache_bytes = std::size_t{256} << 20;
};

// What every session borrows from the process; both must outlive the sessions.
class MaskStore;

struct SessionServices {
  render::RenderThread* renderer = nullptr;
  stream::EncoderPool* encoders = nullptr;
  std::string server_version;
  SessionStore* store = nullptr;  // optional persistence (--state-dir)
  DatasetCatalog* catalog = nullptr;  // optional: --data-root datasets (ListDatasets, OpenDataset)
  std::shared_ptr<SessionMetrics> metrics;  // optional latency/size histograms (GET /metrics)
  MaskStore* masks = nullptr;     // optional selection-mask persistence (--state-dir/masks)
  // Web workbench (issue #7), all optional: downloads (stills, movies) need the store; CPU work
  // (histograms, probes, PNG/movie encoding) runs on `workers` (else on the io threads); movies
  // are MP4 through `ffmpeg` when set, else zips of PNGs.
  DownloadStore* downloads = nullptr;
  io::IoThreadPool* workers = nullptr;
  std::filesystem::path ffmpeg;
};

struct SessionDataset {
  std::shared_ptr<core::Dataset> dataset;
  std::string name;  // "demo" or the data-root-relative path shown to clients
  std::shared_ptr<const core::Timepoint> timepoint;
  // Set for datasets opened through the catalog: timepoints come from its cache, read off the
  // strand. Without it the dataset must be in memory (demo, tests).
  std::shared_ptr<io::StoredDataset> stored;
};

struct JoinRequest {
  ClientId id = 0;
  std::shared_ptr<ClientSink> sink;
  Role role = Role::kViewer;
  std::string token;  // echoed in Welcome so the client can build its share URL
  std::string name;
  std::optional<std::pair<std::uint32_t, std::uint32_t>> viewport;
  std::uint64_t hello_seq = 0;
};

struct SessionStats {
  std::uint64_t renders_submitted = 0;
  std::uint64_t frames_encoded = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t duplicate_frames = 0;
  std::uint64_t frames_superseded = 0;  // replaced for a client whose ack window was full
  std::size_t clients = 0;
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  using Executor = boost::asio::any_io_executor;

  static std::shared_ptr<Session> create(std::string id, SessionTokens tokens, std::uint64_t render_key,
                                         SessionDataset dataset, Executor executor, SessionServices services,
                                         SessionOptions options, std::optional<core::Scene> scene = std::nullopt);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  const std::string& id() const { return id_; }
  const SessionTokens& tokens() const { return tokens_; }
  // The role a token grants in this session (constant-time compares), or nothing.
  std::optional<Role> role_for_token(std::string_view token) const;

  void join(JoinRequest request);
  void leave(ClientId id);
  // Any ClientMessage except Hello (the Client handles that before joining).
  void handle(ClientId id, fluocast::v1::ClientMessage message);
  // Stops rendering and timers; clients are dropped. Idempotent.
  void close();

  SessionStats stats() const;

 private:
  struct InputMark {
    std::uint64_t version = 0;
    std::uint64_t seq = 0;
    std::int64_t received_ns = 0;  // arrival on the steady clock (input-to-frame histogram)
  };
  // Inputs of one client not yet reflected by a fanned-out frame (bounded; oldest merge).
  class InputMarks {
   public:
    void push(InputMark mark);
    // Pops every mark with version <= `version`; returns the newest popped seq or `fallback`.
    // `oldest_received_ns` (when given) gets the oldest popped mark's arrival, 0 if none popped.
    std::uint64_t reflected_by(std::uint64_t version, std::uint64_t fallback,
                               std::int64_t* oldest_received_ns = nullptr);

   private:
    static constexpr std::size_t kCapacity = 32;
    std::array<InputMark, kCapacity> marks_{};
    std::size_t head_ = 0;
    std::size_t size_ = 0;
  };
  struct ClientState {
    ClientId id = 0;
    std::shared_ptr<ClientSink> sink;
    Role role = Role::kViewer;
    std::string name;
    std::array<std::uint64_t, 8> in_flight{};  // frame seqs sent and not yet acknowledged
    int in_flight_count = 0;
    std::optional<FrameParts> pending;  // newest frame held back by a full ack window
    std::uint64_t pending_input_seq = 0;
    InputMarks unreflected;
    std::uint64_t reflected_seq = 0;
    std::optional<std::pair<int, int>> viewport;
    std::uint64_t viewport_order = 0;
    // sessions (issue #5): arrival of the input each in-flight frame first shows (0: none), and
    // the client's own view while it looks around independently (null: it follows).
    std::array<std::int64_t, 8> in_flight_input_ns{};
    std::int64_t pending_input_ns = 0;
    std::shared_ptr<IndependentView> own_view;
  };
  struct RenderMeta {
    std::uint64_t version = 0;
    std::uint64_t scene_revision = 0;
    stream::QualityTier tier = stream::QualityTier::kStill;
    double scale = 1.0;
    int timepoint = 0;
  };
  struct PendingEncode {
    std::shared_ptr<const render::RenderedImage> image;
    RenderMeta meta;
  };

  Session(std::string id, SessionTokens tokens, std::uint64_t render_key, SessionDataset dataset, Executor executor,
          SessionServices services, SessionOptions options, std::optional<core::Scene> scene);
  void schedule_save();
  void save_now();

  // --- on the strand ---
  void do_join(JoinRequest request);
  void do_leave(ClientId id);
  void do_handle(ClientId id, fluocast::v1::ClientMessage message);
  void do_close();
  ClientState* find_client(ClientId id);
  void send_error(ClientState& client, core::Error error, std::uint64_t request_seq);
  void send_control(ClientState& client, OutboundMessage message);
  void broadcast_scene_state(ClientId except);

  void apply_camera(ClientState& client, std::uint64_t seq, const fluocast::v1::Camera& camera);
  void apply_channel_params(ClientState& client, std::uint64_t seq, const fluocast::v1::SetChannelParams& set);
  void apply_view_params(ClientState& client, std::uint64_t seq, const fluocast::v1::SetViewParams& set);
  void apply_groups(ClientState& client, std::uint64_t seq, const fluocast::v1::SetGroups& set);  // render_handler.cpp
  void apply_view_layout(ClientState& client, std::uint64_t seq, const fluocast::v1::SetViewLayout& set);
  // The view a message addresses, or nullptr (render_handler.cpp).
  core::ViewParams* view_by_id(std::uint32_t view_id);
  // Sets a view's camera; with camera sync every view's (render_handler.cpp).
  void set_view_camera(core::ViewParams& view, const core::Camera& camera);
  // `interactive`: a resize in progress (interactive tier until it settles); false for the size
  // announced in Hello, which renders the still at once.
  void apply_viewport(ClientState& client, std::uint64_t seq, const fluocast::v1::Viewport& viewport,
                      bool interactive = true);
  void acknowledge(ClientState& client, const fluocast::v1::FrameAck& ack);
  // Called after an applied change from `client` (nullptr: no client, e.g. the still timer).
  void note_change(ClientState* client, std::uint64_t seq, bool is_input);
  void update_render_size();
  void arm_still_timer();

  void request_render();
  void on_rendered(RenderMeta meta, core::Result<std::shared_ptr<const render::RenderedImage>> result);
  void try_encode();
  void on_encoded(RenderMeta meta, std::shared_ptr<const render::RenderedImage> image,
                  core::Result<stream::EncodedFrame> result);
  void fan_out(const FrameParts& frame);
  void send_frame(ClientState& client, const FrameParts& frame, std::uint64_t input_seq,
                  std::int64_t input_received_ns = 0);

  // --- sessions (issue #5), session_control.cpp: hand-over, presenter, presence, follow /
  // independent views, client quality settings ---
  void handle_session_control(ClientState& client, const fluocast::v1::ClientMessage& message);
  void grant_control(ClientState& client, std::uint64_t seq, ClientId target_id);
  void revoke_control(ClientState& client, std::uint64_t seq, ClientId target_id);
  void take_control(ClientState& client);
  void set_presenter(ClientState& client, std::uint64_t seq, ClientId target_id);
  void set_follow(ClientState& client, std::uint64_t seq, bool independent);
  void apply_client_settings(ClientState& client, std::uint64_t seq, const fluocast::v1::ClientSettings& settings);
  void send_quality(ClientState& client);
  void broadcast_presence();
  void after_role_change();
  // Camera input of `client`: its own view's camera when independent; returns true if handled.
  bool move_own_camera(ClientState& client, std::uint64_t seq, const fluocast::v1::Camera& message);
  // Whether `client` may move the shared camera (while a presenter is set, only the presenter).
  core::Status may_move_shared_camera(const ClientState& client) const;
  void notify_independent_views(const ClientState* source, std::uint64_t seq, bool is_input);
  void close_own_view(ClientState& client);
  std::size_t independent_view_count() const;

  // --- labels (issue #8, label_handler.cpp) ---
  void handle_label_message(ClientState& client, std::uint64_t seq, const fluocast::v1::ClientMessage& message);
  void run_label_job(ClientState& client, std::uint64_t seq, const fluocast::v1::RunBrainbow* brainbow,
                     const fluocast::v1::RunTracking* tracking);
  bool cancel_label_job(std::uint64_t job_id);  // false: not a label job of this session
  void fail_label_job(std::uint64_t job_id, const core::Error& error);
  void finish_label_job(std::uint64_t job_id, label::LiveLabelResult result, std::size_t displayed);
  void label_display_changed();
  void labels_follow_timepoint();  // after the shown timepoint changed
  void reset_labels();             // a new dataset: the old labels mean nothing on it
  void send_label_progress(std::uint64_t job_id, double fraction, int timepoint, bool finished,
                           const std::string& message, fluocast::v1::JobState state);
  void send_label_state(ClientState& client, bool with_first_page);
  core::Status check_label_set(std::uint64_t label_set_id) const;
  void highlight_component(ClientState& client, std::uint64_t seq, const fluocast::v1::HighlightComponent& h);
  void set_label_display(ClientState& client, std::uint64_t seq, const fluocast::v1::SetLabelDisplay& d);
  void send_component_page(ClientState& client, std::uint64_t seq, const fluocast::v1::RequestComponents& r);
  void send_label_csv(ClientState& client, std::uint64_t seq, const fluocast::v1::RequestLabelCsv& r);
  // Components of a channel's selection (issue #9 p5): computed off the strand (streamed channels
  // brick by brick), then the session's label set like a Brainbow set.
  void run_selection_components(ClientState& client, std::uint64_t seq,
                                const fluocast::v1::RunSelectionComponents& run);
  // A label job computed off the strand (components): JobProgress and CancelJob like the render
  // thread's label jobs; `compute` gets a progress callback (false = cancelled) and its result
  // becomes the session's set once its overlay is uploaded on the render thread.
  using OffStrandLabelCompute =
      std::function<core::Result<label::LiveLabelResult>(const std::function<bool(double)>& progress)>;
  void run_off_strand_label_job(ClientState& client, std::uint64_t seq, int channel, label::ComponentsOf kind,
                                OffStrandLabelCompute compute);
  // The computing part of an off-strand label job `job_id` already set up in labels_.job (also a
  // tracking job that did not fit the render thread's whole volumes and goes on sparsely).
  void compute_label_job_off_strand(std::uint64_t job_id, OffStrandLabelCompute compute);
  void finish_off_strand_label_job(std::uint64_t job_id, core::Result<label::LiveLabelResult> result);
  // --- datasets and time (dataset_handler.cpp, time_handler.cpp), on the strand ---
  void list_datasets(ClientState& client, std::uint64_t seq);
  void open_dataset(ClientState& client, std::uint64_t seq, const fluocast::v1::OpenDataset& open);
  void on_dataset_opened(ClientId requester, std::uint64_t seq, core::Result<SessionDataset> opened);
  // CancelJob for the dataset read in flight (issue #7); false: `job_id` is not that read.
  bool cancel_dataset_load(ClientState& client, std::uint64_t seq, std::uint64_t job_id);
  void stop_dataset_load();  // the session closes: the read in flight stops early
  void set_timepoint(ClientState& client, std::uint64_t seq, const fluocast::v1::SetTimepoint& set);
  void apply_playback(ClientState& client, std::uint64_t seq, const fluocast::v1::Playback& playback);
  // Shows timepoint t as soon as its data is in memory: at once when cached, else after a read
  // on the catalog's pool (the newest wish wins; at most one read in flight per session).
  void want_timepoint(int t, ClientId requester);
  void load_wanted_timepoint();
  void on_timepoint_loaded(std::uint64_t generation, int t,
                           core::Result<std::shared_ptr<const core::Timepoint>> result);
  void show_timepoint(int t, std::shared_ptr<const core::Timepoint> data);
  std::shared_ptr<const core::Timepoint> cached_timepoint(int t) const;
  void prefetch_after(int t);
  void start_playback_clock();
  void arm_playback_timer();
  void on_playback_tick();
  void stop_playback(std::string_view reason);
  void broadcast_scene_to_all(bool with_dataset);
  void resume_time_on_join();
  // ---- paint selection (selection_handler.cpp, issue #6) ----
  struct SelectionJobMeta {
    std::uint64_t job_id = 0;
    ClientId client = 0;
    std::uint64_t seq = 0;
    std::uint64_t stroke_id = 0;
    int channel = 0;
    std::string title;
    bool reply_only = false;  // a query: SelectionState to the asking client only
  };
  void start_selection();  // restores stored derived channels, then masks (posted once by create)
  void restore_selection_masks();  // start_selection's second step, once derived channels are back
  void handle_brush(ClientState& client, std::uint64_t seq, const fluocast::v1::Brush& brush);
  void handle_selection_command(ClientState& client, std::uint64_t seq, const fluocast::v1::SelectionCommand& command);
  void handle_channel_calculation(ClientState& client, std::uint64_t seq,
                                  const fluocast::v1::ChannelCalculation& calculation);
  void send_job_progress(const SelectionJobMeta& meta, int state, double fraction, const std::string& message);
  void on_selection_done(const SelectionJobMeta& meta, core::Result<segment::SelectionOutcome> result);
  void submit_selection_job(const SelectionJobMeta& meta, render::ComputeJob job);
  bool cancel_selection_job(std::uint64_t job_id);  // false: not a selection job of this session
  void export_selection(ClientState& client, std::uint64_t seq, int channel);
  // `client` (the requester) may be gone by then: the channel is added for the others all the same.
  // `persist`: also keep it in the state directory (false when it was just restored from there).
  // `recipe` (required on a time series) makes the channel again for other timepoints.
  void add_derived_channel(ClientState* client, std::uint64_t seq, DerivedChannel channel, std::string name,
                           bool persist = true, DerivedRecipe recipe = {});
  // Channel calculations, extract and delete: `compute` runs off the strand (other clients'
  // messages go on) as a job with JobProgress and CancelJob, then its result becomes a channel on
  // the strand unless the timepoint changed meanwhile. Counts against max_selection_jobs.
  void derive_channel_off_strand(ClientState& client, std::uint64_t seq, DerivedChannelTask compute, std::string name,
                                 std::string title, DerivedRecipe recipe = {});
  // Derived channels of a time series (time_handler.cpp). While one is being made the
  // session stays on its timepoint (seeks and playback wait, newest wish wins), so the new channel
  // is made for the timepoint it is added to.
  bool time_waits_for_channel() const;
  // Makes the derived channels `partial` (timepoint t) lacks off the strand, then shows it like a
  // read timepoint (on_timepoint_loaded). Counts as the session's one timepoint load in flight.
  void derive_series_timepoint(std::uint64_t generation, int t, std::shared_ptr<const core::Timepoint> partial);
  // The bounded cache of completed timepoints (derived_timepoint_cache_bytes).
  void remember_derived_timepoint(std::shared_ptr<const core::Timepoint> timepoint);
  std::shared_ptr<const core::Timepoint> derived_timepoint(int t) const;
  void forget_series_recipes();  // a new dataset
  // While playing: the timepoint after t is completed off the strand as t is shown, when its data
  // is already in memory (at most one such job; its result waits in the cache for the tick).
  void derive_ahead_of(int t);
  void schedule_mask_save();
  void save_masks_now();
  // --- web workbench (issue #7): session/workbench_handler.cpp, on the strand ---
  struct Workbench;
  struct MovieJob;
  static std::shared_ptr<Workbench> make_workbench();
  void run_off_strand(std::function<void()> task);
  void handle_workbench(ClientState& client, std::uint64_t seq, const fluocast::v1::ClientMessage& message);
  bool cancel_workbench_job(ClientState& client, std::uint64_t seq, std::uint64_t job_id);  // false: not ours
  void broadcast_job_progress(const JobEntry& job, double fraction, const std::string& message, JobState state);
  void handle_probe(ClientState& client, std::uint64_t seq, const fluocast::v1::Probe& probe);
  void pump_probes();
  void handle_request_still(ClientState& client, std::uint64_t seq, const fluocast::v1::RequestStill& request);
  void handle_export_movie(ClientState& client, std::uint64_t seq, const fluocast::v1::ExportMovie& request);
  void movie_step();
  void movie_frame_done(const std::shared_ptr<MovieJob>& movie, core::Status added);
  void send_histograms(ClientState* only);  // nullptr: every client
  // Called with every timepoint submitted for rendering: a new one gets its histograms sent.
  void note_shown_timepoint(const std::shared_ptr<const core::Timepoint>& timepoint);
  void forget_workbench_client(ClientId id);
  void close_workbench();

  const std::string id_;
  const SessionTokens tokens_;
  const std::uint64_t render_key_;
  SessionDataset dataset_;  // strand only (OpenDataset replaces it)
  boost::asio::strand<Executor> strand_;
  const SessionServices services_;
  const SessionOptions options_;

  // Strand-only state.
  core::Scene scene_;
  std::vector<ClientState> clients_;
  std::uint64_t version_ = 1;           // image state: bumps on scene, viewport and tier changes
  std::uint64_t rendered_version_ = 0;  // version of the newest submitted render
  std::uint64_t fanned_version_ = 0;    // version of the newest fanned-out frame
  bool render_in_flight_ = false;
  bool encode_in_flight_ = false;
  std::optional<PendingEncode> pending_encode_;
  stream::QualityTier tier_ = stream::QualityTier::kStill;
  stream::ResolutionController resolution_;
  int width_;
  int height_;
  std::uint64_t viewport_counter_ = 0;
  std::uint64_t frame_seq_ = 0;
  std::optional<FrameParts> last_frame_;
  stream::FrameDeduplicator dedup_;
  boost::asio::steady_timer still_timer_;
  boost::asio::steady_timer encode_retry_timer_;
  boost::asio::steady_timer render_retry_timer_;
  boost::asio::steady_timer save_timer_;
  bool save_scheduled_ = false;
  bool closed_ = false;
  LabelState labels_;
  // Datasets and time (strand only).
  std::optional<int> wanted_timepoint_;  // not yet loaded; shown once it is
  ClientId wanted_by_ = 0;                // who asked (0: playback or restore)
  bool timepoint_load_in_flight_ = false;
  bool dataset_open_in_flight_ = false;
  // The dataset read in flight: its job (progress, cancel) and read token; null when none.
  struct DatasetLoad;
  std::shared_ptr<DatasetLoad> dataset_load_;
  std::uint64_t dataset_generation_ = 0;  // bumps on OpenDataset: older reads are ignored
  boost::asio::steady_timer playback_timer_;
  boost::asio::steady_timer timepoint_retry_timer_;
  bool playback_timer_armed_ = false;
  std::chrono::steady_clock::time_point next_tick_{};
  stream::QualitySettings quality_;  // the shared view's settings (ClientSettings may change them)
  ClientId presenter_ = 0;           // 0: none (any controller moves the shared camera)
  // Paint selection (strand only): the newest host copy of each channel's mask, which of them
  // still need saving, queued selection jobs, job ids (unique within the session).
  std::vector<std::shared_ptr<const core::Volume>> selection_masks_;
  std::vector<bool> masks_dirty_;
  std::size_t selection_jobs_ = 0;
  std::vector<std::uint64_t> selection_job_ids_;  // queued or running (at most max_selection_jobs)
  std::vector<std::uint64_t> stroke_job_ids_;     // the strokes among them
  // Derived-channel jobs running off the strand: id and the cancel flag their progress polls.
  std::vector<std::pair<std::uint64_t, std::shared_ptr<std::atomic<bool>>>> derived_jobs_;
  int dataset_channels_ = 0;  // channels of the dataset itself; later ones are derived
  // A time series' derived channels: their recipes in channel order, how the dataset's
  // own timepoints are read (set with the first recipe), and the completed timepoints kept.
  std::vector<DerivedRecipe> series_recipes_;
  TimepointReader series_base_;
  std::vector<std::shared_ptr<const core::Timepoint>> derived_timepoints_;  // newest first
  bool derive_ahead_in_flight_ = false;
  boost::asio::steady_timer mask_save_timer_;
  bool mask_save_scheduled_ = false;
  std::shared_ptr<Workbench> workbench_ = make_workbench();

  // Readable from any thread.
  std::atomic<std::uint64_t> renders_submitted_{0};
  std::atomic<std::uint64_t> frames_encoded_{0};
  std::atomic<std::uint64_t> frames_sent_{0};
  std::atomic<std::uint64_t> duplicate_frames_{0};
  std::atomic<std::uint64_t> frames_superseded_{0};
  std::atomic<std::size_t> client_count_{0};
};

}  // namespace fluocast::session
