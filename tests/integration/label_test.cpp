// Issue #8 end to end over the WebSocket: the real fluocast serving a TIFF of 16 touching cells
// (written with io's writer). Brainbow gives a ComponentList of 16 ± 10 %; a highlight changes
// the frame; CSV downloads; cancel stops a job; a viewer is refused; bad parameters give Error and
// start nothing. Tracking on a served three-timepoint series of moving blobs gives three tracks,
// whose labels follow the time slider; opening another dataset drops the label set.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "io/tiff_writer.hpp"
#include "server_process.hpp"
#include "synthetic_cells.hpp"
#include "expect_join.hpp"
#include "image_decode.hpp"
#include "metrics_page.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr auto kJobTimeout = 120s;  // llvmpipe on a loaded machine

struct Joined : JoinedClient {
  std::uint64_t seq = 10;
  bool send(v1::ClientMessage m) {
    m.set_seq(++seq);
    return client->send(m);
  }
};

Joined join(const ServerProcess& server, const std::string& id = "", const std::string& token = "") {
  Joined joined;
  static_cast<JoinedClient&>(joined) = expect_join(server.port(), {id, token, 48, 48});
  return joined;
}

// Acks every frame it passes so the server keeps sending; returns the newest frame seen.
struct FrameWatch {
  std::optional<v1::Frame> last;
  void operator()(Joined& j, const v1::ServerMessage& m) {
    if (!m.has_frame()) return;
    last = m.frame();
    j.client->send(make_frame_ack(++j.seq, m.frame()));
  }
};

std::optional<v1::ServerMessage> wait_for(Joined& j, const std::function<bool(const v1::ServerMessage&)>& match,
                                          std::chrono::milliseconds timeout, FrameWatch* frames = nullptr) {
  return j.client->receive_until(match, timeout, [&](const v1::ServerMessage& m) {
    if (frames != nullptr) (*frames)(j, m);
    else if (m.has_frame()) j.client->send(make_frame_ack(++j.seq, m.frame()));
  });
}

v1::ClientMessage run_brainbow(v1::LabelPreset preset) {
  v1::ClientMessage m;
  auto* r = m.mutable_run_brainbow();
  r->set_channel_index(0);
  r->set_timepoint(0);
  r->mutable_params()->set_seed(5);
  r->mutable_params()->set_preset(preset);
  return m;
}

class LiveLabels : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::path(FLUOCAST_TEST_TMP) / ("label-data-" + std::to_string(::getpid()));
    fs::create_directories(root_ / "series");
    auto scene = label::reference::make_touching_cells({48, 48, 12}, 4, 4, 1, 21);
    scene.noise_amplitude = 0.03;
    ASSERT_TRUE(io::write_tiff(root_ / "cells.tif", label::reference::render_cells(scene).volume).ok());
    // Three blobs drifting ~1 voxel per timepoint, as _T1.._T3 files of one series.
    auto blobs = label::reference::make_touching_cells({40, 40, 8}, 3, 1, 1, 4);
    for (auto& c : blobs.cells) c.radius *= 0.7;  // apart, not touching
    for (int t = 0; t < 3; ++t) {
      ASSERT_TRUE(io::write_tiff(root_ / "series" / ("blobs_T" + std::to_string(t + 1) + ".tif"),
                                 label::reference::render_cells(blobs).volume).ok());
      for (auto& c : blobs.cells) c.centre += glm::dvec3(1.0, 0.5, 0.0);
    }
    auto server = ServerProcess::start(FLUOCAST_BINARY, args("cells.tif"));
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(*server).release();
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
    fs::remove_all(root_);
  }
  static std::vector<std::string> args(const std::string& dataset) {
    return {"serve", "--data-root", root_.string(), "--dataset", dataset, "--port", "0", "--bind", "127.0.0.1",
            "--still-delay-ms", "50"};
  }
  void SetUp() override { ASSERT_NE(server_, nullptr); }

  static inline fs::path root_;
  static inline ServerProcess* server_ = nullptr;
};

TEST_F(LiveLabels, BrainbowListsTheCellsAndHighlightChangesTheFrame) {
  Joined owner = join(*server_);
  FrameWatch frames;
  auto unlabelled = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL; }, 60s);
  ASSERT_TRUE(unlabelled);
  ASSERT_TRUE(owner.send(run_brainbow(v1::LABEL_PRESET_TRACKING)));
  auto list = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_component_list() || m.has_error(); },
                       kJobTimeout, &frames);
  ASSERT_TRUE(list && list->has_component_list()) << (list ? list->DebugString() : "no component list");
  const v1::ComponentList& cl = list->component_list();
  EXPECT_NEAR(double(cl.total_components()), 16.0, 1.6);
  ASSERT_GT(cl.components_size(), 0);
  EXPECT_EQ(cl.components_size(), static_cast<int>(cl.total_components()));
  for (int i = 1; i < cl.components_size(); ++i) EXPECT_GE(cl.components(i - 1).voxels(), cl.components(i).voxels());
  const v1::ComponentStats& largest = cl.components(0);
  EXPECT_GT(largest.volume_um3(), 0.0);
  EXPECT_GT(largest.color().r() + largest.color().g() + largest.color().b(), 0.5f);

  // The labelled still, then the highlighted one: different pictures.
  auto labelled = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL; }, 60s);
  ASSERT_TRUE(labelled);
  owner.client->send(make_frame_ack(++owner.seq, labelled->frame()));
  {
    // A PNG still shows the labels like the session's frame (issue #7 p2: it renders under its
    // own key and borrows the session's overlays).
    v1::ClientMessage still;
    still.mutable_request_still()->set_width(48);
    still.mutable_request_still()->set_height(48);
    ASSERT_TRUE(owner.send(still));
    auto ready = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_still() || m.has_error(); }, 60s);
    ASSERT_TRUE(ready && ready->has_still()) << (ready ? ready->DebugString() : "no still");
    auto got = http_get("127.0.0.1", server_->port(), ready->still().download_url());
    ASSERT_TRUE(got.ok() && got->status == 200);
    const RgbImage png = decode_png_rgb(got->body);
    const RgbImage before = decode_frame_rgb(unlabelled->frame());
    const RgbImage shown = decode_frame_rgb(labelled->frame());
    const auto coloured = changed_pixels(before, shown);
    ASSERT_GT(coloured.size(), static_cast<std::size_t>(48 * 48 / 100)) << "the labels recolour the frame";
    EXPECT_LT(mean_distance(png, shown, coloured), 30.0) << "the still shows the label colours";
    EXPECT_GT(mean_distance(png, before, coloured), 48.0);
  }
  v1::ClientMessage highlight;
  highlight.mutable_highlight_component()->set_label_set_id(cl.label_set_id());
  highlight.mutable_highlight_component()->set_component_id(largest.id());
  ASSERT_TRUE(owner.send(highlight));
  auto state = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_label_state(); }, 30s);
  ASSERT_TRUE(state);
  EXPECT_EQ(state->label_state().highlighted_component(), largest.id());
  auto highlighted = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_frame(); }, 60s);
  ASSERT_TRUE(highlighted);
  EXPECT_NE(highlighted->frame().jpeg(), labelled->frame().jpeg());

  // Components CSV: header + one row per component.
  v1::ClientMessage csv;
  csv.mutable_request_label_csv()->set_label_set_id(cl.label_set_id());
  csv.mutable_request_label_csv()->set_kind(v1::LABEL_CSV_KIND_COMPONENTS);
  ASSERT_TRUE(owner.send(csv));
  auto file = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_label_csv() || m.has_error(); }, 30s);
  ASSERT_TRUE(file && file->has_label_csv()) << (file ? file->DebugString() : "no csv");
  const std::string& text = file->label_csv().csv();
  EXPECT_EQ(text.rfind("id,voxels,volume_um3,", 0), 0u);
  EXPECT_EQ(static_cast<std::uint32_t>(std::count(text.begin(), text.end(), '\n')), cl.total_components() + 1);

  // A second page past the end is empty but well-formed; an unknown label set is an Error.
  v1::ClientMessage page;
  page.mutable_request_components()->set_label_set_id(cl.label_set_id());
  page.mutable_request_components()->set_offset(1000);
  ASSERT_TRUE(owner.send(page));
  auto empty = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_component_list(); }, 30s);
  ASSERT_TRUE(empty);
  EXPECT_EQ(empty->component_list().components_size(), 0);
  page.mutable_request_components()->set_label_set_id(cl.label_set_id() + 999);
  ASSERT_TRUE(owner.send(page));
  auto missing = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_error(); }, 30s);
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->error().code(), "not_found");
}

TEST_F(LiveLabels, CancelStopsTheJobAndViewersAndBadParametersAreRefused) {
  Joined owner = join(*server_);
  // A long job: 4000 iterations of plain propagation.
  v1::ClientMessage slow = run_brainbow(v1::LABEL_PRESET_UNSPECIFIED);
  auto* pass = slow.mutable_run_brainbow()->mutable_params()->add_passes();
  pass->set_measure(v1::LABEL_MEASURE_CONSTANT);
  pass->set_iterations(4000);
  ASSERT_TRUE(owner.send(slow));
  auto progress = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_job_progress() || m.has_error(); }, 30s);
  ASSERT_TRUE(progress && progress->has_job_progress()) << (progress ? progress->DebugString() : "no progress");
  const std::uint64_t job = progress->job_progress().job_id();
  // While it runs a second job is refused.
  ASSERT_TRUE(owner.send(run_brainbow(v1::LABEL_PRESET_THESIS)));
  auto busy = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_error(); }, 30s);
  ASSERT_TRUE(busy);
  EXPECT_EQ(busy->error().code(), "resource_exhausted");
  v1::ClientMessage cancel;
  cancel.mutable_cancel_job()->set_job_id(job);
  ASSERT_TRUE(owner.send(cancel));
  auto done = wait_for(owner, [job](const v1::ServerMessage& m) {
    return m.has_job_progress() && m.job_progress().job_id() == job &&
           m.job_progress().state() == v1::JOB_STATE_CANCELLED;
  }, 30s);
  ASSERT_TRUE(done);
  EXPECT_LT(done->job_progress().fraction(), 1.0f);
  // Nothing of the cancelled job arrives, and the session takes a new job at once.
  auto late = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_component_list(); }, 1500ms);
  EXPECT_FALSE(late);

  // A viewer (token from the share links) is refused; so are bad parameters, which start nothing.
  auto links = http_get("127.0.0.1", server_->port(), "/api/sessions/" + owner.welcome.session_id() + "/links",
                        {"Authorization: Bearer " + owner.welcome.token()});
  ASSERT_TRUE(links.ok() && links->status == 200);
  const auto viewer_at = links->body.find("\"viewer\":\"");
  ASSERT_NE(viewer_at, std::string::npos);
  const auto token_at = links->body.find("&token=", viewer_at) + 7;
  Joined viewer = join(*server_, owner.welcome.session_id(), links->body.substr(token_at, 32));
  ASSERT_EQ(viewer.welcome.role(), v1::ROLE_VIEWER);
  ASSERT_TRUE(viewer.send(run_brainbow(v1::LABEL_PRESET_THESIS)));
  auto denied = wait_for(viewer, [](const v1::ServerMessage& m) { return m.has_error(); }, 30s);
  ASSERT_TRUE(denied);
  EXPECT_EQ(denied->error().code(), "permission_denied");

  v1::ClientMessage bad = run_brainbow(v1::LABEL_PRESET_THESIS);
  bad.mutable_run_brainbow()->mutable_params()->set_foreground_threshold(2.0f);
  ASSERT_TRUE(owner.send(bad));
  auto invalid = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_error() || m.has_job_progress(); }, 30s);
  ASSERT_TRUE(invalid);
  ASSERT_TRUE(invalid->has_error()) << invalid->DebugString();
  EXPECT_EQ(invalid->error().code(), "invalid_argument");
  bad = run_brainbow(v1::LABEL_PRESET_THESIS);
  bad.mutable_run_brainbow()->set_channel_index(7);
  ASSERT_TRUE(owner.send(bad));
  auto channel = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_error() || m.has_job_progress(); }, 30s);
  ASSERT_TRUE(channel && channel->has_error());
  EXPECT_EQ(channel->error().code(), "not_found");
  v1::ClientMessage track;
  track.mutable_run_tracking()->set_first_timepoint(0);
  track.mutable_run_tracking()->set_last_timepoint(3);  // the file has one timepoint
  ASSERT_TRUE(owner.send(track));
  auto range = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_error() || m.has_job_progress(); }, 30s);
  ASSERT_TRUE(range && range->has_error());
  EXPECT_EQ(range->error().code(), "invalid_argument");
}

TEST_F(LiveLabels, TrackingASeriesGivesOneTrackPerBlob) {
  auto series = ServerProcess::start(FLUOCAST_BINARY, args("series"));
  ASSERT_TRUE(series.ok()) << series.error().message;
  Joined owner = join(**series);
  ASSERT_EQ(owner.welcome.dataset().timepoint_count(), 3u);
  v1::ClientMessage track;
  track.mutable_run_tracking()->set_first_timepoint(0);
  track.mutable_run_tracking()->set_last_timepoint(2);
  ASSERT_TRUE(owner.send(track));
  auto tracks = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_tracks() || m.has_error(); }, kJobTimeout);
  ASSERT_TRUE(tracks && tracks->has_tracks()) << (tracks ? tracks->DebugString() : "no tracks");
  EXPECT_EQ(tracks->tracks().track_count(), 3u);
  EXPECT_EQ(tracks->tracks().point_count(), 9u);
  // Cells present from the start are no births; nothing is born, dies, splits or merges later.
  EXPECT_EQ(tracks->tracks().births() + tracks->tracks().deaths() + tracks->tracks().splits() + tracks->tracks().merges(),
            0u);
  ASSERT_EQ(tracks->tracks().tracks_size(), 3);
  for (const auto& t : tracks->tracks().tracks()) {
    EXPECT_EQ(t.first_t(), 0u);
    EXPECT_EQ(t.last_t(), 2u);
  }
  v1::ClientMessage csv;
  csv.mutable_request_label_csv()->set_label_set_id(tracks->tracks().label_set_id());
  csv.mutable_request_label_csv()->set_kind(v1::LABEL_CSV_KIND_TRACKS);
  ASSERT_TRUE(owner.send(csv));
  auto file = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_label_csv() || m.has_error(); }, 30s);
  ASSERT_TRUE(file && file->has_label_csv());
  EXPECT_EQ(file->label_csv().csv().rfind("track_id,t,x_um,y_um,z_um,voxels\n", 0), 0u);

  // The time slider carries the labels along: timepoint 2 shows its own labels and components.
  v1::ClientMessage seek;
  seek.mutable_set_timepoint()->set_timepoint(2);
  ASSERT_TRUE(owner.send(seek));
  auto state = wait_for(owner, [](const v1::ServerMessage& m) {
    return (m.has_label_state() && m.label_state().displayed_timepoint() == 2) || m.has_error();
  }, 30s);
  ASSERT_TRUE(state && state->has_label_state()) << (state ? state->DebugString() : "no label state");
  EXPECT_EQ(state->label_state().label_set_id(), tracks->tracks().label_set_id());
  EXPECT_EQ(state->label_state().component_count(), 3u);
  auto page = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_component_list() || m.has_error(); }, 30s);
  ASSERT_TRUE(page && page->has_component_list());
  EXPECT_EQ(page->component_list().timepoint(), 2u);
  EXPECT_EQ(page->component_list().components_size(), 3);
  FrameWatch frames;
  auto frame = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_frame() && m.frame().timepoint() == 2; },
                        30s, &frames);
  EXPECT_TRUE(frame.has_value()) << "no frame of timepoint 2";

  // Another dataset drops the label set: clients are told there is none.
  v1::ClientMessage open;
  open.mutable_open_dataset()->set_path("cells.tif");
  ASSERT_TRUE(owner.send(open));
  auto cleared = wait_for(owner, [](const v1::ServerMessage& m) {
    return (m.has_label_state() && m.label_state().label_set_id() == 0) || m.has_error();
  }, 30s);
  ASSERT_TRUE(cleared && cleared->has_label_state()) << (cleared ? cleared->DebugString() : "no label state");
  v1::ClientMessage stale;
  stale.mutable_request_components()->set_label_set_id(tracks->tracks().label_set_id());
  ASSERT_TRUE(owner.send(stale));
  auto refused = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_error(); }, 30s);
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(refused->error().code(), "not_found");
}

// Issue #9 p5: Brainbow on a channel streamed from disk (17 MiB of u8 over --cache-mb 16) runs tile
// by tile on the render thread (tiles read off it): frames keep arriving while it runs, the result
// is a Brainbow set (kind BRAINBOW) whose components cover exactly the foreground and number the
// 64 cells within 10 %, the CSV lists them, and the budgets hold (/metrics). The same file held in
// memory (--cache-mb 256) is over the GPU budget for whole label volumes, runs in the same tiles
// and gives the same CSV.
TEST(StreamedLabels, BrainbowOfAStreamedChannelRunsInTilesWhileFramesKeepComing) {
  constexpr int kX = 256, kY = 256, kZ = 272;
  constexpr glm::ivec3 kAt{80, 72, 120};  // the cells' block, across tile faces at 128
  const fs::path root = fs::path(FLUOCAST_TEST_TMP) / ("streamed-labels-" + std::to_string(::getpid()));
  fs::create_directories(root);
  auto scene = label::reference::make_touching_cells({96, 96, 24}, 8, 8, 1, 21);
  scene.noise_amplitude = 0.03;
  const auto cells = label::reference::render_cells(scene);
  const auto block = cells.volume.as<const std::uint8_t>();
  std::uint64_t foreground = 0;
  for (auto v : block) foreground += static_cast<float>(v * (1.0 / 255.0)) >= 0.1f ? 1 : 0;
  {
    std::ofstream out(root / "cells.nrrd", std::ios::binary);
    out << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: " << kX << " " << kY << " " << kZ
        << "\nspacings: 0.5 0.5 1\nencoding: raw\n\n";
    std::vector<char> plane(static_cast<std::size_t>(kX) * kY);
    for (int z = 0; z < kZ; ++z) {
      std::fill(plane.begin(), plane.end(), 3);  // dim, below the threshold
      const int bz = z - kAt.z;
      if (bz >= 0 && bz < scene.dims.z)
        for (int y = 0; y < scene.dims.y; ++y)
          for (int x = 0; x < scene.dims.x; ++x)
            plane[static_cast<std::size_t>(y + kAt.y) * kX + (x + kAt.x)] =
                static_cast<char>(block[cells.volume.index(x, y, bz)]);
      out.write(plane.data(), static_cast<std::streamsize>(plane.size()));
    }
  }
  struct Outcome {
    std::string csv;
    std::uint32_t components = 0;
    int frames_during_job = 0;
    v1::LabelSetKind kind = v1::LABEL_SET_KIND_UNSPECIFIED;
  };
  const auto label_file = [&](bool streamed) -> std::optional<Outcome> {
    auto server = ServerProcess::start(
        FLUOCAST_BINARY, {"serve", "--data-root", root.string(), "--dataset", "cells.nrrd", "--port", "0", "--bind",
                          "127.0.0.1", "--still-delay-ms", "50", "--cache-mb", streamed ? "16" : "256",
                          "--brick-cache-mb", "8", "--gpu-budget-mb", "48"});
    if (!server.ok()) {
      ADD_FAILURE() << server.error().message;
      return std::nullopt;
    }
    Joined owner = join(**server);
    auto first = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_frame(); }, 60s);
    if (!first) return std::nullopt;
    if (!owner.send(run_brainbow(v1::LABEL_PRESET_TRACKING))) return std::nullopt;
    // While the job runs, move the camera at every progress report: frames must keep coming.
    Outcome out;
    bool running = false;
    bool near = false;
    auto list = owner.client->receive_until(
        [](const v1::ServerMessage& m) { return m.has_component_list() || m.has_error(); }, kJobTimeout,
        [&](const v1::ServerMessage& m) {
          if (m.has_label_state()) out.kind = m.label_state().kind();
          if (m.has_frame()) {
            if (running) ++out.frames_during_job;
            owner.client->send(make_frame_ack(++owner.seq, m.frame()));
          }
          if (!m.has_job_progress()) return;
          running = m.job_progress().state() == v1::JOB_STATE_RUNNING && m.job_progress().kind() == "brainbow";
          if (!running) return;
          v1::ClientMessage camera;
          *camera.mutable_camera() = owner.welcome.scene().view().camera();
          near = !near;
          camera.mutable_camera()->set_distance(owner.welcome.scene().view().camera().distance() * (near ? 0.8 : 1.1));
          owner.send(camera);
        });
    if (!list || !list->has_component_list()) {
      ADD_FAILURE() << (list ? list->DebugString() : "no component list");
      return std::nullopt;
    }
    const v1::ComponentList& cl = list->component_list();
    out.components = cl.total_components();
    v1::ClientMessage csv;
    csv.mutable_request_label_csv()->set_label_set_id(cl.label_set_id());
    csv.mutable_request_label_csv()->set_kind(v1::LABEL_CSV_KIND_COMPONENTS);
    if (!owner.send(csv)) return std::nullopt;
    auto file = wait_for(owner, [](const v1::ServerMessage& m) { return m.has_label_csv() || m.has_error(); }, 30s);
    if (!file || !file->has_label_csv()) {
      ADD_FAILURE() << (file ? file->DebugString() : "no csv");
      return std::nullopt;
    }
    out.csv = file->label_csv().csv();
    auto metrics = get_metrics((*server)->port());
    EXPECT_TRUE(metrics.ok());
    auto m = metrics.ok() ? std::move(*metrics) : std::map<std::string, double>{};
    EXPECT_LE(m["fluocast_gpu_brick_peak_bytes"], 48.0 * 1024 * 1024) << "--gpu-budget-mb 48";
    if (streamed) {
      EXPECT_GT(m["fluocast_host_brick_reads_total"], 0) << "the channel streams";
      EXPECT_LE(m["fluocast_timepoint_cache_bytes"], 16.0 * 1024 * 1024) << "--cache-mb 16";
      EXPECT_LE(m["fluocast_gpu_texture_bytes"], 2.0 * 1024 * 1024) << "no channel became a whole texture";
    }
    return out;
  };
  const auto from_disk = label_file(true);
  const auto in_memory = label_file(false);
  fs::remove_all(root);
  ASSERT_TRUE(from_disk && in_memory);
  std::printf("[streamed-labels] %u components of 64 cells, %d frames during the job (in memory: %u, %d frames)\n",
              from_disk->components, from_disk->frames_during_job, in_memory->components, in_memory->frames_during_job);
  EXPECT_EQ(from_disk->kind, v1::LABEL_SET_KIND_BRAINBOW);
  EXPECT_EQ(in_memory->kind, v1::LABEL_SET_KIND_BRAINBOW);
  EXPECT_NEAR(double(from_disk->components), 64.0, 6.4);
  EXPECT_GE(from_disk->frames_during_job, 2) << "frames keep coming while the tiles are labelled";
  // The CSV: a row per component, covering exactly the foreground.
  const std::string& text = from_disk->csv;
  EXPECT_EQ(text.rfind("id,voxels,volume_um3,", 0), 0u);
  EXPECT_EQ(static_cast<std::uint32_t>(std::count(text.begin(), text.end(), '\n')), from_disk->components + 1);
  std::istringstream rows(text);
  std::string row;
  std::getline(rows, row);
  std::uint64_t labelled = 0;
  while (std::getline(rows, row)) labelled += std::stoull(row.substr(row.find(',') + 1));
  EXPECT_EQ(labelled, foreground);
  EXPECT_EQ(in_memory->csv, from_disk->csv) << "held in memory, the same tiles give the same components";
}

}  // namespace
}  // namespace fluocast::test
