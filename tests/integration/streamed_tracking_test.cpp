// Tracking on channels that cannot be held whole (issue #9 p5) end to end: the real binary serving a
// four-timepoint series (one 17 MiB TIFF per timepoint: a block of moving touching cells in a dark
// volume) under --cache-mb 16, so every timepoint is streamed from disk and drawn in bricks; a
// second server holds the series in memory but under a GPU budget too small for the whole label
// volumes of the render thread's tracking. Both label every timepoint by Synthetic Brainbow tile by
// tile on the render thread (32³ tile cores at --gpu-budget-mb 16) and track sparsely (kind
// TRACKING): their Tracks, tracks and events CSVs and component lists are equal, and equal the
// CPU twin's (tiled Brainbow + SparseTracker) computed here, which keeps touching cells apart where
// threshold components fuse them; the labels follow the time slider; frames keep coming while the
// job runs; the budgets in /metrics hold; cancel stops the job mid-run; bad ranges and a budget
// without room for one 32³ tile get clear errors.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <future>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "expect_join.hpp"
#include "io/tiff_writer.hpp"
#include "label/brainbow.hpp"
#include "label/components.hpp"
#include "label/sparse_tracking.hpp"
#include "label/tracking.hpp"
#include "metrics_page.hpp"
#include "noting_client.hpp"
#include "server_process.hpp"
#include "synthetic_cells.hpp"
#include "tracking_series.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr glm::ivec3 kDims{256, 256, 272};  // u8: 17 MiB per timepoint, over --cache-mb 16
// The cells' block, small for llvmpipe (the tracking preset runs 166 iterations); tile faces at 96
// and 128 in x and 96 in y cut cells, z stays inside one tile layer.
constexpr glm::ivec3 kBlock{72, 56, 20};
constexpr glm::ivec3 kAt{80, 72, 100};
constexpr int kTimepoints = 4;
constexpr int kView = 64;
constexpr double kMiB = 1024.0 * 1024.0;
constexpr std::uint32_t kSeed = 3;

// Timepoint t: the block of 4×3 touching cells, moved by t steps, in a dark volume.
core::Volume series_timepoint(int t) {
  auto scene = label::reference::make_touching_cells(kBlock, 4, 3, 1, 5);
  for (int i = 0; i < t; ++i) scene = label::reference::moved(scene, 2.0, 3 + static_cast<std::uint32_t>(i));
  scene.seed = 40 + static_cast<std::uint32_t>(t);
  const auto cells = label::reference::render_cells(scene);
  core::Volume v(kDims, core::DataType::kU8, cells.volume.spacing_um());
  auto out = v.as<std::uint8_t>();
  const auto block = cells.volume.as<const std::uint8_t>();
  for (int z = 0; z < kBlock.z; ++z)
    for (int y = 0; y < kBlock.y; ++y)
      for (int x = 0; x < kBlock.x; ++x) out[v.index(x + kAt.x, y + kAt.y, z + kAt.z)] = block[cells.volume.index(x, y, z)];
  v.compute_range();
  return v;
}

// The servers' labelling: the tracking preset with the request's seed, in 32³ tile cores (the
// largest whose 40³ box, 2.2 MiB, fits the 8 MiB compute jobs may hold of --gpu-budget-mb 16).
label::BrainbowParams tracking_params() {
  label::BrainbowParams params;
  params.seed = kSeed;
  params.passes = label::tracking_passes();
  return params;
}

std::vector<std::string> serve_args(const fs::path& root, std::vector<std::string> extra) {
  std::vector<std::string> args{"serve", "--data-root", root.string(), "--dataset", "series", "--port", "0",
                                "--bind", "127.0.0.1", "--still-delay-ms", "50"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

std::map<std::string, double> metrics_of(const ServerProcess& server) {
  auto got = get_metrics(server.port());
  EXPECT_TRUE(got.ok()) << (got.ok() ? "" : got.error().message);
  return got.ok() ? *got : std::map<std::string, double>{};
}

// A joined client that acknowledges frames and notes what passes by.
// While a job runs it moves the camera at every progress report, so frames are due throughout.
struct Peer : NotingClient<Peer> {
  std::vector<v1::JobProgress> progress;
  std::optional<v1::LabelState> label_state;
  std::optional<v1::ComponentList> components;
  std::vector<int> frame_timepoints;
  bool running = false;
  bool near = false;
  int frames_during_job = 0;
  void note(const v1::ServerMessage& m) {
    ack(m);
    if (m.has_frame()) {
      frame_timepoints.push_back(static_cast<int>(m.frame().timepoint()));
      if (running) ++frames_during_job;
    }
    if (m.has_label_state()) label_state = m.label_state();
    if (m.has_component_list()) components = m.component_list();
    if (!m.has_job_progress()) return;
    progress.push_back(m.job_progress());
    running = m.job_progress().state() == v1::JOB_STATE_RUNNING;
    if (!running) return;
    v1::ClientMessage camera;
    *camera.mutable_camera() = welcome.scene().view().camera();
    near = !near;
    camera.mutable_camera()->set_distance(welcome.scene().view().camera().distance() * (near ? 0.8 : 1.1));
    send(camera);
  }
  bool send(v1::ClientMessage m) {
    m.set_seq(++seq);
    return client->send(m);
  }
};

Peer join(const ServerProcess& server) {
  Peer p;
  static_cast<JoinedClient&>(p) = expect_join(server.port(), {"", "", kView, kView, "streamed-tracking-test"});
  return p;
}

v1::ClientMessage run_tracking(int first, int last, int channel = 0) {
  v1::ClientMessage m;
  m.mutable_run_tracking()->set_channel_index(static_cast<std::uint32_t>(channel));
  m.mutable_run_tracking()->set_first_timepoint(static_cast<std::uint32_t>(first));
  m.mutable_run_tracking()->set_last_timepoint(static_cast<std::uint32_t>(last));
  m.mutable_run_tracking()->mutable_params()->set_seed(kSeed);
  return m;
}

std::string csv_of(Peer& p, std::uint64_t set, v1::LabelCsvKind kind) {
  v1::ClientMessage m;
  m.mutable_request_label_csv()->set_label_set_id(set);
  m.mutable_request_label_csv()->set_kind(kind);
  EXPECT_TRUE(p.send(m));
  auto file = p.until([](const v1::ServerMessage& msg) { return msg.has_label_csv() || msg.has_error(); }, 30s);
  EXPECT_TRUE(file && file->has_label_csv()) << (file ? file->DebugString() : "no csv");
  if (!file || !file->has_label_csv()) return {};
  EXPECT_FALSE(file->label_csv().truncated());
  return file->label_csv().csv();
}

// What the CPU twin gives: each timepoint labelled by tiled Brainbow with the servers' tiles, tracked
// by SparseTracker (equal to the dense Tracker on the same labels: tests/unit/label).
label::SparseTrackingResult reference_tracking(int first, int last) {
  label::TiledBrainbowOptions tiles;
  tiles.tile_core = 32;
  auto tracked = label::track_sparse(
      [](int t) -> core::Result<std::shared_ptr<const core::Volume>> {
        return std::make_shared<const core::Volume>(series_timepoint(t));
      },
      first, last, label::tiled_brainbow_labeller(tracking_params(), tiles));
  EXPECT_TRUE(tracked.ok()) << (tracked.ok() ? "" : tracked.error().message);
  return tracked.ok() ? std::move(*tracked) : label::SparseTrackingResult{};
}

void expect_list_equals(const v1::ComponentList& list, const label::ComponentTable& table) {
  EXPECT_EQ(list.total_components(), table.count());
  EXPECT_EQ(list.foreground_voxels(), table.foreground_voxels);
  for (const auto& c : list.components()) {
    const label::ComponentStats* expected = table.find(c.id());
    ASSERT_NE(expected, nullptr) << "track " << c.id();
    EXPECT_EQ(c.voxels(), expected->voxels) << "track " << c.id();
    EXPECT_NEAR(c.centroid_um().x(), expected->centroid_um.x, 1e-9);
    EXPECT_NEAR(c.mean_intensity(), expected->mean_intensity, 1e-9);
  }
}

class StreamedTracking : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::path(FLUOCAST_TEST_TMP) / ("streamed-tracking-" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "series");
    for (int t = 0; t < kTimepoints; ++t) {
      ASSERT_TRUE(io::write_tiff(root_ / "series" / ("cells_T" + std::to_string(t) + ".tif"), series_timepoint(t)).ok());
    }
    auto streamed = ServerProcess::start(
        FLUOCAST_BINARY, serve_args(root_, {"--cache-mb", "16", "--brick-cache-mb", "4", "--gpu-budget-mb", "16"}));
    ASSERT_TRUE(streamed.ok()) << streamed.error().message;
    streamed_ = std::move(*streamed);
    // In memory, but the render thread's tracking would keep 36 B per voxel on the GPU: over half
    // the budget, so it goes on sparsely, in the streamed server's tiles (the same budget).
    auto whole = ServerProcess::start(FLUOCAST_BINARY, serve_args(root_, {"--cache-mb", "256", "--gpu-budget-mb", "16"}));
    ASSERT_TRUE(whole.ok()) << whole.error().message;
    whole_ = std::move(*whole);
  }
  static void TearDownTestSuite() {
    for (auto* server : {&streamed_, &whole_}) {
      if (*server) {
        EXPECT_EQ((*server)->stop(), 0) << "a clean exit";
      }
      server->reset();
    }
    fs::remove_all(root_);
  }
  static inline fs::path root_;
  static inline std::unique_ptr<ServerProcess> streamed_;
  static inline std::unique_ptr<ServerProcess> whole_;
};

TEST_F(StreamedTracking, TracksOfAStreamedSeriesEqualTheInMemoryServersAndTheCpuTwin) {
  ASSERT_NE(streamed_, nullptr);
  ASSERT_NE(whole_, nullptr);
  // The CPU twin runs while the servers do.
  auto twin = std::async(std::launch::async, [] { return reference_tracking(0, kTimepoints - 1); });
  Peer s = join(*streamed_);
  Peer w = join(*whole_);
  ASSERT_NE(s.client, nullptr);
  ASSERT_NE(w.client, nullptr);
  ASSERT_EQ(s.welcome.dataset().timepoint_count(), static_cast<std::uint32_t>(kTimepoints));
  for (Peer* p : {&s, &w}) ASSERT_TRUE(p->until([](const v1::ServerMessage& m) { return m.has_frame(); })) << "no first frame";

  // Both servers work at once; the time slider of the streamed one moves while its job runs:
  // frames of timepoint 1 go on, and the finished set shows timepoint 1.
  ASSERT_TRUE(w.send(run_tracking(0, kTimepoints - 1)));
  ASSERT_TRUE(s.send(run_tracking(0, kTimepoints - 1)));
  v1::ClientMessage seek;
  seek.mutable_set_timepoint()->set_timepoint(1);
  ASSERT_TRUE(s.send(seek));
  std::vector<v1::Tracks> tracks;
  for (Peer* p : {&s, &w}) {
    auto got = p->until([](const v1::ServerMessage& m) {
      return m.has_tracks() || m.has_error() ||
             (m.has_job_progress() && m.job_progress().state() == v1::JOB_STATE_FAILED);
    });
    ASSERT_TRUE(got && got->has_tracks()) << (got ? got->DebugString() : "no tracks");
    tracks.push_back(got->tracks());
    ASSERT_TRUE(p->label_state);
    EXPECT_EQ(p->label_state->kind(), v1::LABEL_SET_KIND_TRACKING) << "a Brainbow tracking set";
    EXPECT_EQ(p->label_state->first_timepoint(), 0u);
    EXPECT_EQ(p->label_state->last_timepoint(), static_cast<std::uint32_t>(kTimepoints - 1));
    // JobProgress: queued, per timepoint of the range, done.
    ASSERT_FALSE(p->progress.empty());
    EXPECT_EQ(p->progress.front().kind(), "tracking");
    EXPECT_EQ(p->progress.back().state(), v1::JOB_STATE_DONE);
    EXPECT_EQ(p->progress.back().fraction(), 1.0f);
    std::set<int> timepoints;
    for (const auto& j : p->progress) {
      if (j.state() != v1::JOB_STATE_RUNNING) continue;
      const int t = std::stoi(j.message().substr(j.message().rfind(' ') + 1));
      EXPECT_TRUE(t >= 0 && t < kTimepoints) << j.message();
      timepoints.insert(t);
    }
    EXPECT_GE(timepoints.size(), 2u) << "progress names the timepoint being labelled";
  }
  std::printf("[streamed-tracking] %d frames while the streamed server's job ran\n", s.frames_during_job);
  EXPECT_GE(s.frames_during_job, 2) << "frames keep coming while the timepoints are labelled";

  const label::SparseTrackingResult expected = twin.get();
  ASSERT_EQ(expected.timepoints.size(), static_cast<std::size_t>(kTimepoints));
  // Brainbow keeps the touching cells apart; threshold components fuse them.
  auto fused = label::reference::threshold_labeller(0.1f)(std::make_shared<const core::Volume>(series_timepoint(0)), {});
  ASSERT_TRUE(fused.ok());
  std::printf("[streamed-tracking] 12 touching cells: %zu Brainbow components at t0 (threshold: %zu), %zu tracks\n",
              expected.timepoints[0].table.count(), fused->table.count(), expected.tracks.size());
  EXPECT_LE(fused->table.count(), 2u);
  EXPECT_GE(expected.timepoints[0].table.count(), 9u);
  RecordProperty("tracks", std::to_string(tracks[0].track_count()));
  EXPECT_EQ(tracks[0].track_count(), expected.tracks.size());
  EXPECT_EQ(tracks[0].point_count(), expected.points.size());
  const std::uint64_t streamed_set = tracks[0].label_set_id();
  const std::uint64_t whole_set = tracks[1].label_set_id();
  for (auto& t : tracks) t.clear_label_set_id();
  EXPECT_EQ(tracks[0].SerializeAsString(), tracks[1].SerializeAsString()) << tracks[0].DebugString() << tracks[1].DebugString();

  // The CSVs: equal between the servers and to the dense Tracker's.
  const std::string tracks_csv = csv_of(s, streamed_set, v1::LABEL_CSV_KIND_TRACKS);
  const std::string events_csv = csv_of(s, streamed_set, v1::LABEL_CSV_KIND_TRACK_EVENTS);
  EXPECT_EQ(tracks_csv, label::tracks_csv(expected.points));
  EXPECT_EQ(events_csv, label::track_events_csv(expected.events));
  EXPECT_EQ(csv_of(w, whole_set, v1::LABEL_CSV_KIND_TRACKS), tracks_csv);
  EXPECT_EQ(csv_of(w, whole_set, v1::LABEL_CSV_KIND_TRACK_EVENTS), events_csv);

  // The shown timepoint's components (track IDs): 1 on the streamed server (the slider, which may
  // have reached 1 only after the job), 0 on the other.
  if (s.label_state->displayed_timepoint() != 1u || !s.components || s.components->timepoint() != 1u) {
    ASSERT_TRUE(s.until([](const v1::ServerMessage& m) { return m.has_component_list() && m.component_list().timepoint() == 1; },
                        60s))
        << "the set follows the slider to timepoint 1";
  }
  ASSERT_TRUE(s.components && w.components);
  EXPECT_EQ(s.label_state->displayed_timepoint(), 1u);
  EXPECT_EQ(s.components->timepoint(), 1u);
  expect_list_equals(*s.components, expected.timepoints[1].table);
  EXPECT_EQ(w.components->timepoint(), 0u);
  expect_list_equals(*w.components, expected.timepoints[0].table);
  const auto seen_frame_of = [](Peer& p, int t) {
    if (std::find(p.frame_timepoints.begin(), p.frame_timepoints.end(), t) != p.frame_timepoints.end()) return true;
    return p.until([t](const v1::ServerMessage& m) { return m.has_frame() && static_cast<int>(m.frame().timepoint()) == t; },
                   60s)
        .has_value();
  };
  EXPECT_TRUE(seen_frame_of(s, 1)) << "frames of timepoint 1 arrive";

  // The labels follow the slider: timepoint 2 shows its own (renamed) components.
  seek.mutable_set_timepoint()->set_timepoint(2);
  ASSERT_TRUE(s.send(seek));
  auto state = s.until([](const v1::ServerMessage& m) {
    return (m.has_label_state() && m.label_state().displayed_timepoint() == 2) || m.has_error();
  }, 60s);
  ASSERT_TRUE(state && state->has_label_state()) << (state ? state->DebugString() : "no label state");
  EXPECT_EQ(state->label_state().component_count(), expected.timepoints[2].table.count());
  auto page = s.until([](const v1::ServerMessage& m) { return m.has_component_list() || m.has_error(); }, 30s);
  ASSERT_TRUE(page && page->has_component_list());
  EXPECT_EQ(page->component_list().timepoint(), 2u);
  expect_list_equals(page->component_list(), expected.timepoints[2].table);
  EXPECT_TRUE(seen_frame_of(s, 2)) << "frames of timepoint 2, labels drawn in bricks, arrive";

  // The streamed server's budgets held throughout.
  auto m = metrics_of(*streamed_);
  for (const char* name : {"fluocast_host_brick_peak_bytes", "fluocast_gpu_brick_peak_bytes", "fluocast_gpu_texture_bytes",
                           "fluocast_timepoint_cache_bytes"}) {
    RecordProperty(name, std::to_string(m[name]));
  }
  EXPECT_GT(m["fluocast_bricked_frames_total"], 0) << "the series is drawn in bricks";
  EXPECT_LE(m["fluocast_host_brick_peak_bytes"], 4.0 * kMiB) << "--brick-cache-mb 4";
  EXPECT_LE(m["fluocast_gpu_brick_peak_bytes"], 16.0 * kMiB) << "--gpu-budget-mb 16";
  EXPECT_LE(m["fluocast_timepoint_cache_bytes"], 16.0 * kMiB) << "--cache-mb 16";
  EXPECT_LE(m["fluocast_gpu_texture_bytes"], 4.0 * kMiB) << "no whole timepoint or label volume on the GPU";
}

TEST_F(StreamedTracking, CancelStopsTheJobAndBadRangesAreRefused) {
  ASSERT_NE(streamed_, nullptr);
  Peer s = join(*streamed_);
  ASSERT_NE(s.client, nullptr);
  ASSERT_TRUE(s.until([](const v1::ServerMessage& m) { return m.has_frame(); })) << "no first frame";
  ASSERT_TRUE(s.send(run_tracking(0, kTimepoints - 1)));
  // Cancelled while a timepoint is being labelled on the render thread.
  auto running = s.until([](const v1::ServerMessage& m) {
    return m.has_error() || (m.has_job_progress() && m.job_progress().state() == v1::JOB_STATE_RUNNING &&
                             m.job_progress().fraction() > 0.0f);
  }, 60s);
  ASSERT_TRUE(running && running->has_job_progress()) << (running ? running->DebugString() : "no progress");
  const std::uint64_t job = running->job_progress().job_id();
  v1::ClientMessage cancel;
  cancel.mutable_cancel_job()->set_job_id(job);
  ASSERT_TRUE(s.send(cancel));
  auto cancelled = s.until([job](const v1::ServerMessage& m) {
    return m.has_tracks() || (m.has_job_progress() && m.job_progress().job_id() == job &&
                              m.job_progress().state() != v1::JOB_STATE_RUNNING && m.job_progress().state() != v1::JOB_STATE_QUEUED);
  }, 60s);
  ASSERT_TRUE(cancelled && cancelled->has_job_progress()) << (cancelled ? cancelled->DebugString() : "timeout");
  EXPECT_EQ(cancelled->job_progress().state(), v1::JOB_STATE_CANCELLED);
  auto late = s.until([](const v1::ServerMessage& m) { return m.has_tracks(); }, 2s);
  EXPECT_FALSE(late) << "nothing of the cancelled job arrives";

  const std::vector<std::pair<v1::ClientMessage, std::string>> bad = {
      {run_tracking(2, 1), "invalid_argument"},
      {run_tracking(1, 1), "invalid_argument"},
      {run_tracking(0, kTimepoints), "invalid_argument"},
      {run_tracking(0, 2, 5), "not_found"},
  };
  for (const auto& [message, code] : bad) {
    ASSERT_TRUE(s.send(message));
    auto refused = s.until([](const v1::ServerMessage& m) { return m.has_error() || m.has_job_progress(); }, 30s);
    ASSERT_TRUE(refused && refused->has_error()) << (refused ? refused->DebugString() : "timeout");
    EXPECT_EQ(refused->error().code(), code) << message.DebugString();
    EXPECT_FALSE(refused->error().message().empty());
  }
  // The session takes a new job at once and finishes it.
  ASSERT_TRUE(s.send(run_tracking(1, 3)));
  auto tracks = s.until([](const v1::ServerMessage& m) { return m.has_tracks() || m.has_error(); });
  ASSERT_TRUE(tracks && tracks->has_tracks()) << (tracks ? tracks->DebugString() : "no tracks");
  std::size_t points = 0;  // one per component of timepoints 1..3
  for (const auto& labelled : reference_tracking(1, 3).timepoints) points += labelled.table.count();
  EXPECT_EQ(tracks->tracks().point_count(), points);
}

// Not even a 32³ tile's box (2.2 MiB) fits what compute jobs may hold of --gpu-budget-mb 1: the
// job fails with a clear message (sizes, the knob, no paths), no label set appears, and frames go on.
TEST(StreamedTrackingBudget, ATileOverTheBudgetIsRefusedClearly) {
  const fs::path root = fs::path(FLUOCAST_TEST_TMP) / ("streamed-tracking-tight-" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "series");
  for (int t = 0; t < 2; ++t) {
    ASSERT_TRUE(io::write_tiff(root / "series" / ("cells_T" + std::to_string(t) + ".tif"), series_timepoint(t)).ok());
  }
  auto server = ServerProcess::start(
      FLUOCAST_BINARY, serve_args(root, {"--cache-mb", "16", "--brick-cache-mb", "4", "--gpu-budget-mb", "1"}));
  ASSERT_TRUE(server.ok()) << server.error().message;
  {
    Peer p = join(**server);
    ASSERT_NE(p.client, nullptr);
    ASSERT_TRUE(p.until([](const v1::ServerMessage& m) { return m.has_frame(); })) << "no first frame";
    ASSERT_TRUE(p.send(run_tracking(0, 1)));
    auto failed = p.until([](const v1::ServerMessage& m) {
      return m.has_tracks() || m.has_error() ||
             (m.has_job_progress() && m.job_progress().state() == v1::JOB_STATE_FAILED);
    }, 60s);
    ASSERT_TRUE(failed && failed->has_job_progress()) << (failed ? failed->DebugString() : "timeout");
    const std::string& why = failed->job_progress().message();
    std::printf("[streamed-tracking] refusal: %s\n", why.c_str());
    EXPECT_NE(why.find("in tiles of 32³"), std::string::npos) << why;
    EXPECT_NE(why.find("MiB"), std::string::npos) << why;
    EXPECT_NE(why.find("--gpu-budget-mb"), std::string::npos) << why;
    EXPECT_EQ(why.find(root.string()), std::string::npos) << "no paths: " << why;
    EXPECT_FALSE(p.label_state && p.label_state->label_set_id() != 0) << "no label set";
    // The scene goes on: a camera move still gets a frame.
    const std::size_t frames = p.frame_timepoints.size();
    v1::ClientMessage camera;
    *camera.mutable_camera() = p.welcome.scene().view().camera();
    camera.mutable_camera()->set_distance(p.welcome.scene().view().camera().distance() * 0.9);
    ASSERT_TRUE(p.send(camera));
    EXPECT_TRUE(p.until([](const v1::ServerMessage& m) { return m.has_frame(); }, 60s)) << "frames after the refusal";
    EXPECT_GT(p.frame_timepoints.size(), frames);
  }
  EXPECT_EQ((*server)->stop(), 0) << "a clean exit";
  fs::remove_all(root);
}

}  // namespace
}  // namespace fluocast::test
