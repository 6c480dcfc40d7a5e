// Datasets and time series end to end: the real fluocast binary serving a --data-root with a
// small generated time series (tiny TIFF timepoints written at test time with io's writer).
// Frames advance through timepoints in order, seek and loop work, pause holds, the playback state
// reaches late joiners and survives a restart, datasets are listed (protocol and HTTP) and
// opened, and bad paths, corrupt files and viewers get clear errors while the session lives on.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/volume.hpp"
#include "io/tiff_writer.hpp"
#include "server_process.hpp"
#include "expect_join.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr int kTimepoints = 6;

// Timepoint t: a bright 4x4x4 cube whose x position moves with t, so every frame differs.
core::Volume moving_cube(int t) {
  core::Volume v({24, 16, 8}, core::DataType::kU8, {1.0, 1.0, 1.0});
  auto data = v.as<std::uint8_t>();
  for (int z = 2; z < 6; ++z) {
    for (int y = 6; y < 10; ++y) {
      for (int x = 2 + 3 * t; x < 6 + 3 * t; ++x) data[v.index(x, y, z)] = 250;
    }
  }
  return v;
}

fs::path make_data_root(const std::string& tag) {
  const fs::path root = fs::path(FLUOCAST_TEST_TMP) / ("time-root-" + tag + "-" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "series");
  for (int t = 0; t < kTimepoints; ++t) {
    EXPECT_TRUE(io::write_tiff(root / "series" / ("cells_T" + std::to_string(t) + ".tif"), moving_cube(t)).ok());
  }
  EXPECT_TRUE(io::write_tiff(root / "single.tif", moving_cube(1)).ok());
  std::ofstream(root / "broken.tif") << "II*";  // a TIFF signature and nothing else
  return root;
}

std::vector<std::string> serve_args(const fs::path& root, std::vector<std::string> extra = {}) {
  std::vector<std::string> args{"serve", "--data-root", root.string(), "--dataset", "series", "--port", "0",
                                "--bind", "127.0.0.1", "--no-adaptive", "--still-delay-ms", "50"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

struct Joined : JoinedClient {
  std::uint64_t seq = 10;
  std::uint64_t next_seq() { return ++seq; }
};

Joined join(const ServerProcess& server, const std::string& id = "", const std::string& token = "") {
  Joined joined;
  static_cast<JoinedClient&>(joined) = expect_join(server.port(), {id, token, 48, 32});
  return joined;
}

void send_playback(Joined& j, bool playing, float fps, bool loop) {
  v1::ClientMessage m;
  m.set_seq(j.next_seq());
  m.mutable_playback()->set_playing(playing);
  m.mutable_playback()->set_fps(fps);
  m.mutable_playback()->set_loop(loop);
  ASSERT_TRUE(j.client->send(m));
}

void send_seek(Joined& j, std::uint32_t t) {
  v1::ClientMessage m;
  m.set_seq(j.next_seq());
  m.mutable_set_timepoint()->set_timepoint(t);
  ASSERT_TRUE(j.client->send(m));
}

void send_open(Joined& j, const std::string& path) {
  v1::ClientMessage m;
  m.set_seq(j.next_seq());
  m.mutable_open_dataset()->set_path(path);
  ASSERT_TRUE(j.client->send(m));
}

// Receives (acking every frame) until `match` accepts a message or the timeout passes; every
// frame's timepoint is appended to `timepoints`.
std::optional<v1::ServerMessage> receive_acking(Joined& j, const std::function<bool(const v1::ServerMessage&)>& match,
                                                std::chrono::milliseconds timeout,
                                                std::vector<std::uint32_t>* timepoints = nullptr) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto m = j.client->receive(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()));
    if (!m) break;
    if (m->has_frame()) {
      j.client->send(make_frame_ack(j.next_seq(), m->frame()));
      if (timepoints != nullptr) timepoints->push_back(m->frame().timepoint());
    }
    if (match(*m)) return m;
  }
  return std::nullopt;
}

bool is_frame_at(const v1::ServerMessage& m, std::uint32_t t) { return m.has_frame() && m.frame().timepoint() == t; }
bool is_error(const v1::ServerMessage& m) { return m.has_error(); }

class TimeSeries : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = make_data_root("suite");
    auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(root_, {"--cache-mb", "16"}));
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(*server).release();
  }
  static void TearDownTestSuite() {
    if (server_ != nullptr) {
      EXPECT_EQ(server_->stop(), 0);
    }
    delete server_;
    server_ = nullptr;
    fs::remove_all(root_);
  }
  void SetUp() override { ASSERT_NE(server_, nullptr); }
  Joined join_new() {
    Joined j = join(*server_);
    EXPECT_TRUE(receive_acking(j, [](const v1::ServerMessage& m) { return m.has_frame(); }, 60s)) << "first frame";
    return j;
  }
  static inline ServerProcess* server_ = nullptr;
  static inline fs::path root_;
};

TEST_F(TimeSeries, PlaybackShowsEveryTimepointInOrderAndStopsAtTheEnd) {
  Joined owner = join_new();
  EXPECT_EQ(owner.welcome.dataset().timepoint_count(), static_cast<std::uint32_t>(kTimepoints));
  EXPECT_EQ(owner.welcome.scene().dataset(), "series");
  EXPECT_EQ(owner.welcome.scene().timepoint(), 0u);
  EXPECT_FALSE(owner.welcome.scene().playback().playing());
  EXPECT_FLOAT_EQ(owner.welcome.scene().playback().fps(), 10.0f);

  send_playback(owner, true, 8.0f, false);
  std::vector<std::uint32_t> seen;
  auto stopped = receive_acking(
      owner, [](const v1::ServerMessage& m) { return m.has_scene_state() && !m.scene_state().scene().playback().playing(); },
      60s, &seen);
  ASSERT_TRUE(stopped) << "playback did not stop at the end of a non-looping series";
  EXPECT_EQ(stopped->scene_state().scene().timepoint(), static_cast<std::uint32_t>(kTimepoints - 1));
  // The last frame may still be on its way.
  if (seen.empty() || seen.back() != kTimepoints - 1) {
    receive_acking(owner, [](const auto& m) { return is_frame_at(m, kTimepoints - 1); }, 30s, &seen);
  }
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back(), static_cast<std::uint32_t>(kTimepoints - 1));
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_LE(seen[i - 1], seen[i]) << "frames went back in time";
  EXPECT_GE(std::set<std::uint32_t>(seen.begin(), seen.end()).size(), 3u) << "playback skipped nearly everything";
}

TEST_F(TimeSeries, SeekLoopAndPause) {
  Joined owner = join_new();
  send_seek(owner, 3);
  ASSERT_TRUE(receive_acking(owner, [](const auto& m) { return is_frame_at(m, 3); }, 30s)) << "no frame at the seeked timepoint";

  send_playback(owner, true, 20.0f, true);
  std::vector<std::uint32_t> seen;
  bool wrapped = false;
  receive_acking(
      owner,
      [&](const v1::ServerMessage& m) {
        if (m.has_frame() && seen.size() >= 2 && seen[seen.size() - 2] > m.frame().timepoint()) wrapped = true;
        return wrapped;
      },
      60s, &seen);
  EXPECT_TRUE(wrapped) << "a looping playback never wrapped around";

  send_playback(owner, false, 20.0f, true);
  // Once the pause takes effect (renders still in flight may land first; llvmpipe under load is
  // slow) no new frames come: at 20 fps a running playback would never leave a 1.5 s gap.
  bool quiet = false;
  std::uint32_t paused_at = seen.empty() ? 0 : seen.back();
  const auto quiet_deadline = std::chrono::steady_clock::now() + 60s;
  while (!quiet && std::chrono::steady_clock::now() < quiet_deadline) {
    std::vector<std::uint32_t> during;
    receive_acking(owner, [](const auto&) { return false; }, 1500ms, &during);
    quiet = during.empty();
    if (!during.empty()) paused_at = during.back();
  }
  EXPECT_TRUE(quiet) << "frames kept coming while paused";

  // Out of range: an error, and the session keeps working.
  send_seek(owner, kTimepoints);
  auto error = receive_acking(owner, is_error, 10s);
  ASSERT_TRUE(error);
  EXPECT_EQ(error->error().code(), "invalid_argument");
  // Seeking to the timepoint already shown changes nothing (no frame): take another one.
  const std::uint32_t target = (paused_at + 2) % kTimepoints;
  send_seek(owner, target);
  EXPECT_TRUE(receive_acking(owner, [&](const auto& m) { return is_frame_at(m, target); }, 30s))
      << "no frame at " << target << " (paused at " << paused_at << ")";
}

TEST_F(TimeSeries, LateJoinerSeesPlaybackStateAndFramesSayTheirTimepoint) {
  Joined owner = join_new();
  send_playback(owner, true, 5.0f, true);
  ASSERT_TRUE(receive_acking(owner, [](const auto& m) { return m.has_frame() && m.frame().timepoint() > 0; }, 30s));
  Joined late = join(*server_, owner.welcome.session_id(), owner.welcome.token());
  EXPECT_TRUE(late.welcome.scene().playback().playing());
  EXPECT_FLOAT_EQ(late.welcome.scene().playback().fps(), 5.0f);
  EXPECT_TRUE(late.welcome.scene().playback().loop());
  std::vector<std::uint32_t> seen;
  receive_acking(late, [&](const auto&) { return std::set<std::uint32_t>(seen.begin(), seen.end()).size() >= 2; }, 30s, &seen);
  EXPECT_GE(std::set<std::uint32_t>(seen.begin(), seen.end()).size(), 2u) << "the late joiner's frames did not advance";
  send_playback(owner, false, 5.0f, true);
  auto paused = receive_acking(
      late, [](const auto& m) { return m.has_scene_state() && !m.scene_state().scene().playback().playing(); }, 10s);
  EXPECT_TRUE(paused) << "the other client was not told about the pause";
}

TEST_F(TimeSeries, ListsAndOpensDatasetsAndRefusesBadPaths) {
  Joined owner = join_new();
  v1::ClientMessage list;
  list.set_seq(owner.next_seq());
  list.mutable_list_datasets();
  ASSERT_TRUE(owner.client->send(list));
  auto listed = receive_acking(owner, [](const auto& m) { return m.has_dataset_list(); }, 30s);
  ASSERT_TRUE(listed);
  std::set<std::string> paths;
  for (const auto& e : listed->dataset_list().entries()) {
    paths.insert(e.path());
    if (e.path() == "series") {
      EXPECT_EQ(e.info().timepoint_count(), static_cast<std::uint32_t>(kTimepoints));
    }
    if (e.path() == "broken.tif") {
      EXPECT_FALSE(e.error().empty());
    }
  }
  EXPECT_EQ(paths, (std::set<std::string>{"broken.tif", "series", "single.tif"}));

  for (auto [path, code] : std::vector<std::pair<std::string, std::string>>{{"../secret.tif", "permission_denied"},
                                                                           {"/etc/passwd", "permission_denied"},
                                                                           {"missing.tif", "not_found"}}) {
    send_open(owner, path);
    auto error = receive_acking(owner, is_error, 20s);
    ASSERT_TRUE(error) << path;
    EXPECT_EQ(error->error().code(), code) << path << ": " << error->error().message();
    EXPECT_EQ(error->error().message().find(root_.string()), std::string::npos) << error->error().message();
  }
  send_open(owner, "broken.tif");
  auto corrupt = receive_acking(owner, is_error, 20s);
  ASSERT_TRUE(corrupt);
  EXPECT_NE(corrupt->error().message().find("broken.tif"), std::string::npos) << corrupt->error().message();
  EXPECT_EQ(corrupt->error().message().find(root_.string()), std::string::npos) << corrupt->error().message();

  // Still alive on the old dataset: a seek renders.
  send_seek(owner, 2);
  ASSERT_TRUE(receive_acking(owner, [](const auto& m) { return is_frame_at(m, 2); }, 30s));

  send_open(owner, "single.tif");
  auto switched = receive_acking(owner, [](const auto& m) { return m.has_scene_state() && m.scene_state().has_dataset(); }, 30s);
  ASSERT_TRUE(switched);
  EXPECT_EQ(switched->scene_state().scene().dataset(), "single.tif");
  EXPECT_EQ(switched->scene_state().dataset().timepoint_count(), 1u);
  EXPECT_EQ(switched->scene_state().dataset().size_x(), 24u);
  EXPECT_EQ(switched->scene_state().scene().timepoint(), 0u);
  EXPECT_TRUE(receive_acking(owner, [](const auto& m) { return is_frame_at(m, 0); }, 30s)) << "no frame after opening";
  // A single timepoint cannot play.
  send_playback(owner, true, 10.0f, true);
  auto refused = receive_acking(owner, is_error, 10s);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->error().code(), "invalid_argument");
}

TEST_F(TimeSeries, ViewersMayListButNotOpenSeekOrPlay) {
  Joined owner = join_new();
  const std::string links_path = "/api/sessions/" + owner.welcome.session_id() + "/links";
  auto links = http_get("127.0.0.1", server_->port(), links_path, {"Authorization: Bearer " + owner.welcome.token()});
  ASSERT_TRUE(links.ok());
  const auto token_at = links->body.find("&token=") + 7;
  const std::string viewer_token = links->body.substr(token_at, 32);
  Joined viewer = join(*server_, owner.welcome.session_id(), viewer_token);
  ASSERT_EQ(viewer.welcome.role(), v1::ROLE_VIEWER);

  send_open(viewer, "single.tif");
  send_seek(viewer, 4);
  send_playback(viewer, true, 10.0f, true);
  for (int i = 0; i < 3; ++i) {
    auto denied = receive_acking(viewer, is_error, 10s);
    ASSERT_TRUE(denied) << i;
    EXPECT_EQ(denied->error().code(), "permission_denied");
  }
  v1::ClientMessage list;
  list.set_seq(viewer.next_seq());
  list.mutable_list_datasets();
  ASSERT_TRUE(viewer.client->send(list));
  EXPECT_TRUE(receive_acking(viewer, [](const auto& m) { return m.has_dataset_list(); }, 30s));

  // HTTP listing: a token of any role of a live session, nothing without one.
  EXPECT_EQ(http_get("127.0.0.1", server_->port(), "/api/datasets")->status, 401);
  EXPECT_EQ(http_get("127.0.0.1", server_->port(), "/api/datasets", {"Authorization: Bearer nope"})->status, 401);
  auto json = http_get("127.0.0.1", server_->port(), "/api/datasets", {"Authorization: Bearer " + viewer_token});
  ASSERT_TRUE(json.ok());
  EXPECT_EQ(json->status, 200);
  EXPECT_EQ(json->content_type, "application/json");
  EXPECT_NE(json->body.find(R"({"path":"series","folder":true,)"), std::string::npos) << json->body;
  EXPECT_NE(json->body.find(R"("t":6})"), std::string::npos) << json->body;
  EXPECT_EQ(json->body.find(root_.string()), std::string::npos) << json->body;
}

TEST(TimeSeriesPersistence, TimepointPlaybackAndOpenedDatasetSurviveARestart) {
  const fs::path root = make_data_root("persist");
  const fs::path state = fs::path(FLUOCAST_TEST_TMP) / ("time-state-" + std::to_string(::getpid()));
  fs::remove_all(state);
  std::string id, token;
  {
    auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(root, {"--state-dir", state.string()}));
    ASSERT_TRUE(server.ok()) << server.error().message;
    Joined owner = join(**server);
    id = owner.welcome.session_id();
    token = owner.welcome.token();
    send_seek(owner, 4);
    ASSERT_TRUE(receive_acking(owner, [](const auto& m) { return is_frame_at(m, 4); }, 60s));
    send_playback(owner, false, 3.0f, false);
    std::this_thread::sleep_for(400ms);
    EXPECT_EQ((*server)->stop(), 0);
  }
  {
    auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(root, {"--state-dir", state.string()}));
    ASSERT_TRUE(server.ok());
    Joined again = join(**server, id, token);
    EXPECT_FLOAT_EQ(again.welcome.scene().playback().fps(), 3.0f);
    EXPECT_FALSE(again.welcome.scene().playback().loop());
    EXPECT_TRUE(receive_acking(again, [](const auto& m) { return is_frame_at(m, 4); }, 60s))
        << "the restored session does not show its saved timepoint";
    send_open(again, "single.tif");
    ASSERT_TRUE(receive_acking(again, [](const auto& m) { return m.has_scene_state() && m.scene_state().has_dataset(); }, 30s));
    std::this_thread::sleep_for(400ms);
    EXPECT_EQ((*server)->stop(), 0);
  }
  auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(root, {"--state-dir", state.string()}));
  ASSERT_TRUE(server.ok());
  Joined third = join(**server, id, token);
  EXPECT_EQ(third.welcome.scene().dataset(), "single.tif") << "the opened dataset was not restored";
  EXPECT_EQ(third.welcome.dataset().timepoint_count(), 1u);
  server->reset();
  fs::remove_all(state);
  fs::remove_all(root);
}

}  // namespace
}  // namespace fluocast::test
