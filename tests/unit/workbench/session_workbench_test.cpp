// The workbench messages through a real Session with a fake render thread: histograms after
// Welcome, probe answers, PNG stills and movie exports as one-time downloads, progress, cancel,
// and bad requests answered with errors.
#include <png.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <set>

#include <boost/asio/io_context.hpp>
#include <gtest/gtest.h>

#include "core/demo_dataset.hpp"
#include "fake_render_thread.hpp"
#include "io/io_thread_pool.hpp"
#include "io/tiff_writer.hpp"
#include "session/client.hpp"
#include "session/dataset_catalog.hpp"
#include "session/download_store.hpp"
#include "session/session_registry.hpp"
#include "session_test_support.hpp"
#include "stream/encoder_pool.hpp"

namespace fluocast::test {
namespace {

using namespace std::chrono_literals;

class WorkbenchHarness {
 public:
  explicit WorkbenchHarness(session::DatasetCatalog* catalog = nullptr)
      : renderer(FakeRenderThread::Mode::kImmediate, 0.5), workers(2, 64) {
    auto pool = stream::EncoderPool::start({.threads = 1, .queue_capacity = 8});
    encoders = std::move(*pool);
    auto store = session::DownloadStore::create();
    downloads = std::move(*store);
    const session::SessionDataset dataset = small_demo_dataset();
    session::SessionServices services{&renderer, encoders.get(), "test"};
    services.downloads = downloads.get();
    services.workers = &workers;
    services.catalog = catalog;
    session::RegistryOptions options;
    options.session = quiet_options();
    options.session.max_still_size = 256;
    registry = std::make_unique<session::SessionRegistry>(io.get_executor(), services, dataset, options);
  }
  ~WorkbenchHarness() {
    registry->close_all();
    pump_until([] { return false; }, 20ms);
  }
  bool pump_until(const std::function<bool()>& done, std::chrono::milliseconds timeout = 10s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      io.restart();
      io.poll();
      if (done()) return true;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return false;
  }
  // Joins a new session and waits for its first frame.
  std::unique_ptr<TestClient> join() {
    auto client = std::make_unique<TestClient>(*registry);
    client->send(hello_message(1, "", "", 64, 48));
    pump_until([&] { return !client->sink->frames().empty(); });
    return client;
  }

  boost::asio::io_context io;
  FakeRenderThread renderer;
  io::IoThreadPool workers;
  std::unique_ptr<stream::EncoderPool> encoders;
  std::unique_ptr<session::DownloadStore> downloads;
  std::unique_ptr<session::SessionRegistry> registry;
};

std::vector<v1::ServerMessage> of_kind(const RecordingSink& sink, v1::ServerMessage::MsgCase kind) {
  std::vector<v1::ServerMessage> out;
  for (auto& m : sink.messages()) {
    if (m.msg_case() == kind) out.push_back(m);
  }
  return out;
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

TEST(SessionWorkbench, HistogramsFollowWelcome) {
  WorkbenchHarness h;
  auto client = h.join();
  ASSERT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kHistogram) >= 3; }));
  const auto histograms = of_kind(*client->sink, v1::ServerMessage::kHistogram);
  std::set<std::uint32_t> channels;
  for (const auto& m : histograms) {
    EXPECT_EQ(m.histogram().counts_size(), 256);
    std::uint64_t total = 0;
    for (auto c : m.histogram().counts()) total += c;
    EXPECT_EQ(total, 16u * 16u * 8u);
    EXPECT_EQ(m.histogram().voxels(), total);
    channels.insert(m.histogram().channel_index());
  }
  EXPECT_EQ(channels.size(), 3u) << "one per demo channel";
  // A second client of the same session gets the cached histograms right after its Welcome.
  auto welcome = of_kind(*client->sink, v1::ServerMessage::kWelcome).front().welcome();
  TestClient second(*h.registry);
  second.send(hello_message(1, welcome.session_id(), welcome.token(), 64, 48));
  ASSERT_TRUE(h.pump_until([&] { return second.sink->count(v1::ServerMessage::kHistogram) >= 3; }));
  const auto messages = second.sink->messages();
  ASSERT_TRUE(messages[0].has_welcome());
  EXPECT_TRUE(messages[1].has_histogram());
}

TEST(SessionWorkbench, ProbeAnswersWithValuesPerChannel) {
  WorkbenchHarness h;
  auto client = h.join();
  v1::ClientMessage m;
  m.set_seq(5);
  m.mutable_probe()->set_x(0.5f);
  m.mutable_probe()->set_y(0.5f);
  client->send(m);
  ASSERT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kProbeResult) == 1; }));
  const auto r = of_kind(*client->sink, v1::ServerMessage::kProbeResult).front().probe_result();
  EXPECT_EQ(r.request_seq(), 5u);
  EXPECT_EQ(r.values_size(), 3) << "one per demo channel";
  EXPECT_TRUE(r.hit()) << "the demo's centre is bright";
  EXPECT_LT(r.voxel_x(), 16u);
  m.set_seq(6);
  m.mutable_probe()->set_x(1.5f);
  client->send(m);
  ASSERT_TRUE(h.pump_until([&] { return !client->sink->errors().empty(); }));
  EXPECT_EQ(client->sink->errors().back().code(), "invalid_argument");
  EXPECT_EQ(client->sink->errors().back().request_seq(), 6u);
}

TEST(SessionWorkbench, StillIsAOneTimePngDownloadOfTheRequestedSize) {
  WorkbenchHarness h;
  auto client = h.join();
  v1::ClientMessage m;
  m.set_seq(9);
  m.mutable_request_still()->set_width(120);
  m.mutable_request_still()->set_height(90);
  client->send(m);
  ASSERT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kStill) == 1; }));
  const auto still = of_kind(*client->sink, v1::ServerMessage::kStill).front().still();
  EXPECT_EQ(still.request_seq(), 9u);
  EXPECT_EQ(still.width(), 120u);
  EXPECT_EQ(still.height(), 90u);
  ASSERT_TRUE(still.download_url().starts_with("/api/downloads/"));
  auto download = h.downloads->take(still.download_url().substr(15));
  ASSERT_TRUE(download.has_value());
  EXPECT_EQ(download->content_type, "image/png");
  const std::string png = read_file(download->path);
  EXPECT_EQ(png.size(), still.bytes());
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  ASSERT_NE(png_image_begin_read_from_memory(&image, png.data(), png.size()), 0);
  EXPECT_EQ(image.width, 120u);
  EXPECT_EQ(image.height, 90u);
  png_image_free(&image);
  std::filesystem::remove(download->path);

  // Larger than the cap (256 here): shrunk with the aspect kept.
  m.set_seq(10);
  m.mutable_request_still()->set_width(1024);
  m.mutable_request_still()->set_height(512);
  client->send(m);
  ASSERT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kStill) == 2; }));
  const auto capped = of_kind(*client->sink, v1::ServerMessage::kStill).back().still();
  EXPECT_EQ(capped.width(), 256u);
  EXPECT_EQ(capped.height(), 128u);

  m.set_seq(11);
  m.mutable_request_still()->set_width(0);
  client->send(m);
  ASSERT_TRUE(h.pump_until([&] { return !client->sink->errors().empty(); }));
  EXPECT_EQ(client->sink->errors().back().request_seq(), 11u);
}

v1::ClientMessage movie_message(std::uint64_t seq, std::uint32_t frames) {
  v1::ClientMessage m;
  m.set_seq(seq);
  auto* e = m.mutable_export_movie();
  e->set_kind(v1::MOVIE_KIND_ROTATION);
  e->set_degrees(360.0f);
  e->set_frames(frames);
  e->set_fps(10.0f);
  e->set_width(40);
  e->set_height(30);
  return m;
}

TEST(SessionWorkbench, MovieExportReportsProgressAndEndsInAZip) {
  WorkbenchHarness h;
  auto client = h.join();
  client->send(movie_message(20, 6));
  ASSERT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kMovieReady) == 1; }));
  const auto ready = of_kind(*client->sink, v1::ServerMessage::kMovieReady).front().movie_ready();
  EXPECT_EQ(ready.format(), "zip");
  EXPECT_EQ(ready.frames(), 6u);
  EXPECT_EQ(ready.request_seq(), 20u);
  auto download = h.downloads->take(ready.download_url().substr(15));
  ASSERT_TRUE(download.has_value());
  EXPECT_EQ(download->content_type, "application/zip");
  const std::string zip = read_file(download->path);
  std::size_t pngs = 0;
  for (std::size_t at = zip.find("frame_"); at != std::string::npos; at = zip.find("frame_", at + 1)) ++pngs;
  EXPECT_EQ(pngs, 12u) << "each frame named in its local header and in the directory";
  std::filesystem::remove(download->path);

  const auto progress = of_kind(*client->sink, v1::ServerMessage::kJobProgress);
  ASSERT_GE(progress.size(), 3u);
  float last = -1.0f;
  for (const auto& p : progress) {
    EXPECT_EQ(p.job_progress().job_id(), ready.job_id());
    EXPECT_EQ(p.job_progress().kind(), "movie");
    EXPECT_GE(p.job_progress().fraction(), last);
    last = p.job_progress().fraction();
  }
  EXPECT_EQ(progress.back().job_progress().state(), v1::JOB_STATE_DONE);
  // The interactive path kept working: the session still answers a camera move with a frame.
  const auto frames_before = client->sink->frames().size();
  client->send(camera_message(30, 0.4));
  EXPECT_TRUE(h.pump_until([&] { return client->sink->frames().size() > frames_before; }));
}

TEST(SessionWorkbench, CancelStopsTheMovieAndRemovesItsFile) {
  WorkbenchHarness h;
  auto client = h.join();
  client->send(movie_message(40, 3000));
  ASSERT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kJobProgress) >= 3; }));
  const auto job = of_kind(*client->sink, v1::ServerMessage::kJobProgress).front().job_progress().job_id();
  // A second export in the same session is refused while one runs.
  client->send(movie_message(41, 2));
  ASSERT_TRUE(h.pump_until([&] { return !client->sink->errors().empty(); }));
  EXPECT_EQ(client->sink->errors().back().code(), "resource_exhausted");
  v1::ClientMessage cancel;
  cancel.set_seq(42);
  cancel.mutable_cancel_job()->set_job_id(job);
  client->send(cancel);
  ASSERT_TRUE(h.pump_until([&] {
    auto p = of_kind(*client->sink, v1::ServerMessage::kJobProgress);
    return !p.empty() && p.back().job_progress().state() != v1::JOB_STATE_RUNNING;
  }));
  const auto final = of_kind(*client->sink, v1::ServerMessage::kJobProgress).back().job_progress();
  EXPECT_EQ(final.state(), v1::JOB_STATE_CANCELLED);
  EXPECT_LT(final.fraction(), 1.0f);
  EXPECT_EQ(client->sink->count(v1::ServerMessage::kMovieReady), 0u);
  h.pump_until([] { return false; }, 50ms);
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(h.downloads->folder())) ++files;
  EXPECT_EQ(files, 0u) << "the partial movie was deleted";
  // Unknown jobs are an error; a new export works again.
  cancel.mutable_cancel_job()->set_job_id(job + 100);
  client->send(cancel);
  ASSERT_TRUE(h.pump_until([&] { return client->sink->errors().back().code() == "not_found"; }));
  client->send(movie_message(43, 2));
  EXPECT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kMovieReady) == 1; }));
}

// Movie exports and selection jobs (both on JobProgress/CancelJob) draw their ids from one
// allocator: a selection started first in a fresh process once got the same id as the movie.
TEST(SessionWorkbench, MovieAndSelectionJobIdsNeverCollide) {
  WorkbenchHarness h;
  auto client = h.join();
  v1::ClientMessage clear;
  clear.set_seq(60);
  clear.mutable_selection_command()->set_channel_index(0);
  clear.mutable_selection_command()->set_action(v1::SelectionCommand::ACTION_CLEAR);
  client->send(clear);  // the fake renderer refuses the compute job: the selection job fails
  const auto selection_ids = [&] {
    std::set<std::uint64_t> ids;
    for (const auto& p : of_kind(*client->sink, v1::ServerMessage::kJobProgress)) {
      if (p.job_progress().kind() == "selection") ids.insert(p.job_progress().job_id());
    }
    return ids;
  };
  ASSERT_TRUE(h.pump_until([&] { return !selection_ids().empty(); }));
  client->send(movie_message(61, 3000));
  std::uint64_t movie = 0;
  ASSERT_TRUE(h.pump_until([&] {
    for (const auto& p : of_kind(*client->sink, v1::ServerMessage::kJobProgress)) {
      if (p.job_progress().kind() == "movie") movie = p.job_progress().job_id();
    }
    return movie != 0;
  }));
  const auto selections = selection_ids();
  ASSERT_EQ(selections.size(), 1u);
  EXPECT_NE(*selections.begin(), movie);
  // Cancelling the (finished) selection's id leaves the movie running.
  v1::ClientMessage cancel;
  cancel.set_seq(62);
  cancel.mutable_cancel_job()->set_job_id(*selections.begin());
  client->send(cancel);
  ASSERT_TRUE(h.pump_until([&] { return !client->sink->errors().empty() && client->sink->errors().back().request_seq() == 62; }));
  EXPECT_EQ(client->sink->errors().back().code(), "not_found");
  const auto movie_states = [&] {
    std::vector<v1::JobState> states;
    for (const auto& p : of_kind(*client->sink, v1::ServerMessage::kJobProgress)) {
      if (p.job_progress().job_id() == movie) states.push_back(p.job_progress().state());
    }
    return states;
  };
  EXPECT_EQ(movie_states().back(), v1::JOB_STATE_RUNNING);
  cancel.set_seq(63);
  cancel.mutable_cancel_job()->set_job_id(movie);
  client->send(cancel);
  EXPECT_TRUE(h.pump_until([&] { return movie_states().back() == v1::JOB_STATE_CANCELLED; }));
}

// A client looking around on its own camera (SetFollow{independent}) probes and saves what it
// sees, not the shared view. Also: the still's render key is not the independent view's (the
// first session's key and the first client's id are both 1 in a fresh process).
TEST(SessionWorkbench, IndependentClientsProbeAndSaveTheirOwnView) {
  WorkbenchHarness h;
  auto client = h.join();
  const auto probe = [&](std::uint64_t seq) {
    v1::ClientMessage m;
    m.set_seq(seq);
    m.mutable_probe()->set_x(0.5f);
    m.mutable_probe()->set_y(0.5f);
    const auto before = client->sink->count(v1::ServerMessage::kProbeResult);
    client->send(m);
    EXPECT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kProbeResult) > before; }));
    return of_kind(*client->sink, v1::ServerMessage::kProbeResult).back().probe_result();
  };
  const auto still = [&](std::uint64_t seq) {
    v1::ClientMessage m;
    m.set_seq(seq);
    m.mutable_request_still()->set_width(64);
    m.mutable_request_still()->set_height(48);
    const auto before = client->sink->count(v1::ServerMessage::kStill);
    client->send(m);
    EXPECT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kStill) > before; }));
    const auto s = of_kind(*client->sink, v1::ServerMessage::kStill).back().still();
    auto download = h.downloads->take(s.download_url().substr(15));
    EXPECT_TRUE(download.has_value());
    if (!download) return std::string();
    std::string bytes = read_file(download->path);
    std::filesystem::remove(download->path);
    return bytes;
  };
  const auto shared_probe = probe(70);
  ASSERT_TRUE(shared_probe.hit());
  const std::string shared_png = still(71);

  v1::ClientMessage go;
  go.set_seq(72);
  go.mutable_set_follow()->set_independent(true);
  client->send(go);
  h.pump_until([] { return false; }, 50ms);
  const auto frames = client->sink->frames().size();
  client->send(camera_message(73, std::numbers::pi / 2));  // its own camera turns 90° about y
  const std::string own_png = still(74);                    // right after: both jobs in flight
  EXPECT_TRUE(h.pump_until([&] { return client->sink->frames().size() > frames; })) << "the own view still renders";
  EXPECT_FALSE(own_png.empty());
  EXPECT_NE(own_png, shared_png) << "the still shows the client's own camera";
  const auto own_probe = probe(75);
  ASSERT_TRUE(own_probe.hit());
  const auto& a = shared_probe.position_um();
  const auto& b = own_probe.position_um();
  EXPECT_GT(std::abs(a.x() - b.x()) + std::abs(a.y() - b.y()) + std::abs(a.z() - b.z()), 0.1)
      << "the probe's ray follows the client's own camera";

  v1::ClientMessage back;
  back.set_seq(76);
  back.mutable_set_follow()->set_independent(false);
  client->send(back);
  h.pump_until([] { return false; }, 50ms);
  EXPECT_EQ(still(77), shared_png) << "following again: the shared view's still";
}

// Opening a dataset is a long job too: every client's job list shows it while the file is read
// (with a growing fraction, cancellable), then done or failed (with the reason).
TEST(SessionWorkbench, OpeningADatasetShowsAsALoadingJob) {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / ("fluocast-workbench-open-" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  core::Volume volume({8, 6, 4}, core::DataType::kU8, {0.5, 0.5, 2.0});
  ASSERT_TRUE(io::write_tiff(root / "cells.tif", volume).ok());
  std::ofstream(root / "broken.tif") << "II*\0 this is not really a tiff";
  session::CatalogOptions options;
  options.roots = {root};
  options.store.cache_bytes = 1 << 20;
  auto catalog = session::DatasetCatalog::create(options);
  ASSERT_TRUE(catalog.ok()) << catalog.error().message;
  {
    WorkbenchHarness h(catalog->get());
    auto client = h.join();
    const auto loading = [&] {
      std::vector<v1::JobProgress> out;
      for (const auto& p : of_kind(*client->sink, v1::ServerMessage::kJobProgress)) {
        if (p.job_progress().kind() == "loading") out.push_back(p.job_progress());
      }
      return out;
    };
    v1::ClientMessage open;
    open.set_seq(80);
    open.mutable_open_dataset()->set_path("cells.tif");
    client->send(open);
    ASSERT_TRUE(h.pump_until([&] { auto l = loading(); return !l.empty() && l.back().state() != v1::JOB_STATE_RUNNING; }));
    auto jobs = loading();
    ASSERT_GE(jobs.size(), 3u) << "start, at least one read report, end";
    EXPECT_EQ(jobs[0].state(), v1::JOB_STATE_RUNNING);
    EXPECT_EQ(jobs[0].title(), "Opening cells.tif");
    EXPECT_TRUE(jobs[0].cancellable());
    EXPECT_EQ(jobs[0].request_seq(), 80u);
    for (std::size_t i = 1; i + 1 < jobs.size(); ++i) {
      EXPECT_EQ(jobs[i].job_id(), jobs[0].job_id());
      EXPECT_EQ(jobs[i].state(), v1::JOB_STATE_RUNNING);
      EXPECT_GT(jobs[i].fraction(), 0.0f) << "reports carry the fraction read";
      EXPECT_GE(jobs[i].fraction(), jobs[i - 1].fraction());
    }
    EXPECT_EQ(jobs.back().job_id(), jobs[0].job_id());
    EXPECT_EQ(jobs.back().state(), v1::JOB_STATE_DONE);
    EXPECT_EQ(jobs.back().fraction(), 1.0f);
    EXPECT_FALSE(jobs.back().cancellable());
    const std::size_t first_job_messages = jobs.size();

    open.set_seq(81);
    open.mutable_open_dataset()->set_path("broken.tif");
    client->send(open);
    ASSERT_TRUE(h.pump_until([&] {
      return loading().size() >= first_job_messages + 2 && loading().back().state() != v1::JOB_STATE_RUNNING;
    }));
    jobs = loading();
    EXPECT_NE(jobs[first_job_messages].job_id(), jobs[0].job_id());
    EXPECT_EQ(jobs.back().state(), v1::JOB_STATE_FAILED);
    EXPECT_FALSE(jobs.back().message().empty());
    EXPECT_EQ(jobs.back().message().find(root.string()), std::string::npos) << "no internal path";

    // A cancel for a job that has ended is a clear error, and the dataset stays.
    v1::ClientMessage cancel;
    cancel.set_seq(82);
    cancel.mutable_cancel_job()->set_job_id(jobs[0].job_id());
    client->send(cancel);
    ASSERT_TRUE(h.pump_until([&] { return !of_kind(*client->sink, v1::ServerMessage::kError).empty() &&
                                          of_kind(*client->sink, v1::ServerMessage::kError).back().error().request_seq() == 82u; }));
    EXPECT_EQ(of_kind(*client->sink, v1::ServerMessage::kError).back().error().code(), "not_found");
  }
  fs::remove_all(root);
}

TEST(SessionWorkbench, BadMovieRequestsAreErrors) {
  WorkbenchHarness h;
  auto client = h.join();
  auto expect_error = [&](v1::ClientMessage m, const char* code) {
    const auto before = client->sink->errors().size();
    client->send(m);
    ASSERT_TRUE(h.pump_until([&] { return client->sink->errors().size() > before; })) << m.DebugString();
    EXPECT_EQ(client->sink->errors().back().code(), code) << m.DebugString();
  };
  auto m = movie_message(50, 0);
  expect_error(m, "invalid_argument");
  m = movie_message(51, 4);
  m.mutable_export_movie()->set_fps(0.0f);
  expect_error(m, "invalid_argument");
  m = movie_message(52, 4);
  m.mutable_export_movie()->set_kind(v1::MOVIE_KIND_UNSPECIFIED);
  expect_error(m, "invalid_argument");
  m = movie_message(53, 4);
  m.mutable_export_movie()->set_format(v1::MOVIE_FORMAT_MP4);  // no ffmpeg in this harness
  expect_error(m, "unsupported");
  m = movie_message(54, 4);
  m.mutable_export_movie()->set_kind(v1::MOVIE_KIND_TIME);
  m.mutable_export_movie()->set_first_timepoint(5);  // the demo has one timepoint
  expect_error(m, "invalid_argument");
  m = movie_message(55, 4);
  m.mutable_export_movie()->set_degrees(std::nanf(""));
  expect_error(m, "invalid_argument");
  m = movie_message(56, 4);
  m.mutable_export_movie()->set_single_view(true);
  m.mutable_export_movie()->set_view_id(1);  // one view in the layout
  expect_error(m, "not_found");
}

// Probes and stills address a view of the layout: a view the layout lacks is an error that
// names the layout; in a side-by-side layout view 1 answers.
TEST(SessionWorkbench, ProbesAndStillsAddressAViewOfTheLayout) {
  WorkbenchHarness h;
  auto client = h.join();
  auto expect_error = [&](v1::ClientMessage m, const char* code) {
    const auto before = client->sink->errors().size();
    client->send(m);
    ASSERT_TRUE(h.pump_until([&] { return client->sink->errors().size() > before; })) << m.DebugString();
    EXPECT_EQ(client->sink->errors().back().code(), code) << m.DebugString();
    EXPECT_NE(client->sink->errors().back().message().find("1 view"), std::string::npos);
  };
  v1::ClientMessage probe;
  probe.set_seq(80);
  probe.mutable_probe()->set_view_id(1);
  probe.mutable_probe()->set_x(0.5f);
  probe.mutable_probe()->set_y(0.5f);
  expect_error(probe, "not_found");
  v1::ClientMessage still;
  still.set_seq(81);
  still.mutable_request_still()->set_width(32);
  still.mutable_request_still()->set_height(32);
  still.mutable_request_still()->set_view_id(1);
  still.mutable_request_still()->set_single_view(true);
  expect_error(still, "not_found");

  v1::ClientMessage layout;
  layout.set_seq(82);
  layout.mutable_set_view_layout()->set_layout(v1::VIEW_LAYOUT_SIDE_BY_SIDE);
  client->send(layout);
  probe.set_seq(83);
  const auto before = client->sink->count(v1::ServerMessage::kProbeResult);
  client->send(probe);
  ASSERT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kProbeResult) > before; }));
  const auto r = of_kind(*client->sink, v1::ServerMessage::kProbeResult).back().probe_result();
  EXPECT_EQ(r.view_id(), 1u);
  EXPECT_EQ(r.request_seq(), 83u);
  still.set_seq(84);
  const auto stills = client->sink->count(v1::ServerMessage::kStill);
  client->send(still);
  ASSERT_TRUE(h.pump_until([&] { return client->sink->count(v1::ServerMessage::kStill) > stills; }));
  EXPECT_EQ(of_kind(*client->sink, v1::ServerMessage::kStill).back().still().width(), 32u);
}

}  // namespace
}  // namespace fluocast::test
