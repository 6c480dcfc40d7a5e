// Paint selection over the WebSocket (issue #6) against the real server on a small demo volume:
// a stroke selects voxels and the next frame shows the tint, erase removes some, undo/redo restore
// exact counts, viewers and bad strokes are refused with nothing changed, the mask survives a
// restart with --state-dir, and export returns an 8-bit TIFF.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>

#include <gtest/gtest.h>
#include <turbojpeg.h>

#include "core/volume.hpp"
#include "io/open_dataset.hpp"
#include "io/tiff_writer.hpp"
#include "server_process.hpp"
#include "expect_join.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
using namespace std::chrono_literals;

constexpr int kView = 64;

std::vector<std::string> serve_args(const std::filesystem::path& state_dir) {
  return {"serve", "--demo", "--demo-size", "48x48x16", "--port", "0", "--bind", "127.0.0.1", "--state-dir",
          state_dir.string()};
}

std::vector<std::uint8_t> decode_rgb(const std::string& jpeg, int& width, int& height) {
  tjhandle handle = tjInitDecompress();
  int subsampling = 0;
  int colorspace = 0;
  std::vector<std::uint8_t> rgb;
  auto* data = reinterpret_cast<const unsigned char*>(jpeg.data());
  if (tjDecompressHeader3(handle, data, static_cast<unsigned long>(jpeg.size()), &width, &height, &subsampling,
                          &colorspace) == 0) {
    rgb.resize(static_cast<std::size_t>(width) * height * 3);
    tjDecompress2(handle, data, static_cast<unsigned long>(jpeg.size()), rgb.data(), width, 0, height, TJPF_RGB, 0);
  }
  tjDestroy(handle);
  return rgb;
}

// A joined client that acknowledges every frame it sees and remembers the newest one.
struct Peer : JoinedClient {
  std::uint64_t seq = 10;
  std::optional<v1::Frame> last_frame;
  std::optional<v1::Frame> last_still;
  std::vector<v1::JobProgress> progress;

  void note(const v1::ServerMessage& m) {
    if (m.has_frame()) {
      client->send(make_frame_ack(++seq, m.frame()));
      last_frame = m.frame();
      if (m.frame().tier() == v1::QUALITY_TIER_STILL) last_still = m.frame();
    }
    if (m.has_job_progress()) progress.push_back(m.job_progress());
  }
  std::optional<v1::ServerMessage> until(const std::function<bool(const v1::ServerMessage&)>& match,
                                         std::chrono::milliseconds timeout = 90s) {
    auto m = client->receive_until(
        [&](const v1::ServerMessage& msg) {
          if (match(msg)) return true;
          note(msg);
          return false;
        },
        timeout);
    if (m) note(*m);
    return m;
  }
  std::optional<v1::SelectionState> state_of_stroke(std::uint64_t stroke_id) {
    auto m = until([&](const v1::ServerMessage& msg) {
      return (msg.has_selection_state() && msg.selection_state().stroke_id() == stroke_id) || msg.has_error();
    });
    if (!m || !m->has_selection_state()) {
      ADD_FAILURE() << "no SelectionState for stroke " << stroke_id << ": " << (m ? m->DebugString() : "timeout");
      return std::nullopt;
    }
    return m->selection_state();
  }
  std::optional<v1::Error> error() {
    auto m = until([](const v1::ServerMessage& msg) { return msg.has_error() || msg.has_selection_state(); }, 30s);
    if (!m || !m->has_error()) return std::nullopt;
    return m->error();
  }
  void command(v1::SelectionCommand::Action action, std::uint32_t channel = 0) {
    v1::ClientMessage m;
    m.set_seq(++seq);
    m.mutable_selection_command()->set_channel_index(channel);
    m.mutable_selection_command()->set_action(action);
    ASSERT_TRUE(client->send(m));
  }
  // The next SelectionState after `action` (stroke id 0).
  std::optional<v1::SelectionState> after(v1::SelectionCommand::Action action) {
    command(action);
    return state_of_stroke(0);
  }
};

Peer join(const ServerProcess& server, const std::string& id = "", const std::string& token = "") {
  Peer joined;
  static_cast<JoinedClient&>(joined) = expect_join(server.port(), {id, token, kView, kView});
  return joined;
}

v1::ClientMessage stroke(Peer& p, std::uint64_t stroke_id, v1::BrushType type, double x0, double x1, double r1 = 6,
                         double r2 = 16) {
  return make_stroke({++p.seq, stroke_id, type, x0, x1, 9, r1, r2, kView}, p.welcome.scene().view().camera());
}

class Selection : public ::testing::Test {
 protected:
  void SetUp() override {
    state_dir_ = std::filesystem::path(FLUOCAST_TEST_TMP) / ("selection-" + std::to_string(::getpid()) + "-" +
                                                             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(state_dir_);
  }
  void TearDown() override { std::filesystem::remove_all(state_dir_); }
  std::filesystem::path state_dir_;
};

TEST_F(Selection, StrokesEraseUndoRedoRefusalsAndRestart) {
  std::string id, token;
  std::uint64_t kept = 0;
  {
    auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
    ASSERT_TRUE(server.ok()) << server.error().message;
    auto owner = join(**server);
    id = owner.welcome.session_id();
    token = owner.welcome.token();
    ASSERT_TRUE(owner.until([](const v1::ServerMessage& m) { return m.has_frame(); }));
    // The still frame (a stroke's frame is compared with it).
    if (owner.last_frame->tier() != v1::QUALITY_TIER_STILL) {
      ASSERT_TRUE(owner.until([](const v1::ServerMessage& m) {
        return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL;
      }, 60s));
    }
    const std::string before_jpeg = owner.last_frame->jpeg();

    // A stroke across the middle selects voxels.
    ASSERT_TRUE(owner.client->send(stroke(owner, 1, v1::BRUSH_TYPE_SELECT, 0.2, 0.8)));
    auto first = owner.state_of_stroke(1);
    ASSERT_TRUE(first);
    EXPECT_GT(first->selected_voxels(), 0u);
    EXPECT_GT(first->selected_volume_um3(), 0.0);
    EXPECT_EQ(first->undo_steps(), 1u);
    bool saw_done = false;
    for (const auto& p : owner.progress) saw_done = saw_done || (p.kind() == "stroke" && p.state() == v1::JOB_STATE_DONE);
    EXPECT_TRUE(saw_done) << "JobProgress DONE for the stroke";

    // The next frame shows the tint.
    auto tinted = owner.until([](const v1::ServerMessage& m) { return m.has_frame(); }, 60s);
    ASSERT_TRUE(tinted);
    int w0 = 0, h0 = 0, w1 = 0, h1 = 0;
    const auto a = decode_rgb(before_jpeg, w0, h0);
    const auto b = decode_rgb(tinted->frame().jpeg(), w1, h1);
    ASSERT_EQ(a.size(), b.size());
    std::size_t changed = 0;
    for (std::size_t i = 0; i < a.size(); i += 3) {
      const int d = std::abs(a[i] - b[i]) + std::abs(a[i + 1] - b[i + 1]) + std::abs(a[i + 2] - b[i + 2]);
      changed += d > 48 ? 1 : 0;
    }
    EXPECT_GT(changed, a.size() / 3 / 100) << "at least 1% of the pixels take the selection colour";

    // Erase over the left half removes part of it.
    ASSERT_TRUE(owner.client->send(stroke(owner, 2, v1::BRUSH_TYPE_ERASE, 0.2, 0.5)));
    auto erased = owner.state_of_stroke(2);
    ASSERT_TRUE(erased);
    EXPECT_LT(erased->selected_voxels(), first->selected_voxels());

    // Undo and redo restore exact counts.
    auto undone = owner.after(v1::SelectionCommand::ACTION_UNDO);
    ASSERT_TRUE(undone);
    EXPECT_EQ(undone->selected_voxels(), first->selected_voxels());
    EXPECT_EQ(undone->redo_steps(), 1u);
    auto redone = owner.after(v1::SelectionCommand::ACTION_REDO);
    ASSERT_TRUE(redone);
    EXPECT_EQ(redone->selected_voxels(), erased->selected_voxels());
    kept = redone->selected_voxels();

    // Bad strokes: an Error and nothing changes.
    auto nan_stroke = stroke(owner, 3, v1::BRUSH_TYPE_SELECT, 0.2, 0.8);
    nan_stroke.mutable_brush()->mutable_points(2)->set_x(std::numeric_limits<float>::quiet_NaN());
    auto no_points = stroke(owner, 4, v1::BRUSH_TYPE_SELECT, 0.2, 0.8);
    no_points.mutable_brush()->clear_points();
    auto bad_radii = stroke(owner, 5, v1::BRUSH_TYPE_SELECT, 0.2, 0.8, 20, 10);
    for (auto* bad : {&nan_stroke, &no_points, &bad_radii}) {
      ASSERT_TRUE(owner.client->send(*bad));
      auto error = owner.error();
      ASSERT_TRUE(error) << bad->brush().stroke_id();
      EXPECT_EQ(error->code(), "invalid_argument");
      EXPECT_EQ(error->request_seq(), bad->seq());
    }
    auto unchanged = owner.after(v1::SelectionCommand::ACTION_QUERY);
    ASSERT_TRUE(unchanged);
    EXPECT_EQ(unchanged->selected_voxels(), kept);
    EXPECT_EQ(unchanged->undo_steps(), redone->undo_steps());

    // Viewers cannot paint.
    auto links = http_get("127.0.0.1", (*server)->port(), "/api/sessions/" + id + "/links", {"Authorization: Bearer " + token});
    ASSERT_TRUE(links.ok());
    const auto token_at = links->body.find("&token=") + 7;
    auto viewer = join(**server, id, links->body.substr(token_at, 32));
    ASSERT_EQ(viewer.welcome.role(), v1::ROLE_VIEWER);
    ASSERT_TRUE(viewer.client->send(stroke(viewer, 6, v1::BRUSH_TYPE_SELECT, 0.2, 0.8)));
    auto denied = viewer.error();
    ASSERT_TRUE(denied);
    EXPECT_EQ(denied->code(), "permission_denied");

    // Export: an 8-bit TIFF comes back to the asking client.
    owner.command(v1::SelectionCommand::ACTION_EXPORT_TIFF);
    auto exported = owner.until([](const v1::ServerMessage& m) { return m.has_selection_export() || m.has_error(); });
    ASSERT_TRUE(exported && exported->has_selection_export()) << (exported ? exported->DebugString() : "timeout");
    EXPECT_EQ(exported->selection_export().selected_voxels(), kept);
    ASSERT_GT(exported->selection_export().tiff().size(), 8u);
    EXPECT_TRUE(exported->selection_export().tiff().rfind("II*", 0) == 0 || exported->selection_export().tiff().rfind("MM", 0) == 0);
    EXPECT_EQ((*server)->stop(), 0);
  }
  // The mask survives the restart.
  auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
  ASSERT_TRUE(server.ok());
  auto again = join(**server, id, token);
  ASSERT_EQ(again.welcome.session_id(), id);
  auto restored = again.after(v1::SelectionCommand::ACTION_QUERY);
  ASSERT_TRUE(restored);
  EXPECT_EQ(restored->selected_voxels(), kept);
}

// 17 MiB of u16 (> --cache-mb 16): a bright tube along x through the middle (radius 10, value
// 3000) in a dim background (40); `broken`: in 20-voxel pieces with 12-voxel gaps.
bool write_tube_tiff(const std::filesystem::path& path, bool broken) {
  core::Volume volume({256, 256, 136}, core::DataType::kU16, {1.0, 1.0, 1.0});
  auto v = volume.as<std::uint16_t>();
  for (int z = 0; z < 136; ++z)
    for (int y = 0; y < 256; ++y)
      for (int x = 0; x < 256; ++x) {
        const double r = std::hypot(y - 128.0, z - 68.0);
        v[volume.index(x, y, z)] = r < 10.0 && (!broken || x % 32 < 20) ? 3000 : 40;
      }
  return io::write_tiff(path, volume).ok();
}

// Issue #9 p5: a channel streamed from disk (a TIFF larger than --cache-mb) keeps a sparse
// selection. A stroke selects part of its tube, the export holds exactly the selected voxels, and
// after a restart the session's selection is the same voxel for voxel (the same export file).
TEST_F(Selection, AStreamedChannelsSelectionSurvivesARestartAndExports) {
  const auto root = state_dir_ / "data";
  std::filesystem::create_directories(root);
  ASSERT_TRUE(write_tube_tiff(root / "tube.tif", false));
  const std::vector<std::string> args{"serve", "--data-root", root.string(), "--dataset", "tube.tif", "--cache-mb", "16",
                                      "--port", "0", "--bind", "127.0.0.1", "--state-dir", (state_dir_ / "state").string()};
  const auto export_of = [](Peer& p) -> std::string {
    p.command(v1::SelectionCommand::ACTION_EXPORT_TIFF);
    auto m = p.until([](const v1::ServerMessage& msg) { return msg.has_selection_export() || msg.has_error(); });
    if (!m || !m->has_selection_export()) {
      ADD_FAILURE() << "no export: " << (m ? m->DebugString() : "timeout");
      return {};
    }
    return m->selection_export().tiff();
  };
  std::string id, token, first_export;
  std::uint64_t selected = 0;
  {
    auto server = ServerProcess::start(FLUOCAST_BINARY, args);
    ASSERT_TRUE(server.ok()) << server.error().message;
    auto owner = join(**server);
    id = owner.welcome.session_id();
    token = owner.welcome.token();
    ASSERT_TRUE(owner.until([](const v1::ServerMessage& m) { return m.has_frame(); }));
    auto metrics = http_get("127.0.0.1", (*server)->port(), "/metrics");
    ASSERT_TRUE(metrics.ok());
    const auto at = metrics->body.find("\nfluocast_host_brick_reads_total ");
    ASSERT_NE(at, std::string::npos);
    EXPECT_GT(std::stoull(metrics->body.substr(at + 33)), 0u) << "the channel streams from disk";
    ASSERT_TRUE(owner.client->send(stroke(owner, 1, v1::BRUSH_TYPE_SELECT, 0.35, 0.65, 2, 4)));
    auto state = owner.state_of_stroke(1);
    ASSERT_TRUE(state);
    selected = state->selected_voxels();
    EXPECT_GT(selected, 1000u);
    EXPECT_LT(selected, 256u * 3141u) << "part of the tube";
    first_export = export_of(owner);
    std::printf("[streamed-selection] %llu voxels selected, export %zu B\n", static_cast<unsigned long long>(selected),
                first_export.size());
    ASSERT_FALSE(first_export.empty());
    EXPECT_EQ((*server)->stop(), 0);
  }
  // The export holds exactly the selected voxels (255), with the dataset's dims.
  const auto exported = state_dir_ / "export.tif";
  {
    std::ofstream(exported, std::ios::binary) << first_export;
  }
  auto dataset = io::open_dataset(exported.string());
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  auto tp = (*dataset)->timepoint(0);
  ASSERT_TRUE(tp.ok());
  const core::Volume& mask = *(*tp)->channels.front();
  EXPECT_EQ(mask.dims(), glm::ivec3(256, 256, 136));
  ASSERT_EQ(mask.type(), core::DataType::kU8);
  std::uint64_t white = 0;
  for (const std::byte b : mask.bytes()) white += b == std::byte{255} ? 1 : 0;
  EXPECT_EQ(white, selected);
  EXPECT_TRUE(std::filesystem::exists(state_dir_ / "state" / "masks" / (id + ".c0.fsm"))) << "kept as painted bricks";

  auto server = ServerProcess::start(FLUOCAST_BINARY, args);
  ASSERT_TRUE(server.ok()) << server.error().message;
  auto again = join(**server, id, token);
  ASSERT_EQ(again.welcome.session_id(), id);
  auto restored = again.after(v1::SelectionCommand::ACTION_QUERY);
  ASSERT_TRUE(restored);
  EXPECT_EQ(restored->selected_voxels(), selected);
  EXPECT_EQ(export_of(again), first_export) << "the same selection, voxel for voxel";
}

// Issue #9 p5: the components of a selection, through the binary, on a channel streamed from
// disk (a sparse mask, analysed brick by brick) and on the same file held in memory (a dense
// mask): the same stroke gives the same component table and the same CSV; the set is announced as
// SELECTION_COMPONENTS and drawn coloured on the streamed channel; a channel without a selection
// and an unknown channel are clear errors. Brainbow on the streamed channel runs in tiles (kind
// BRAINBOW) and labels exactly its foreground.
TEST_F(Selection, ComponentsOfAStreamedSelectionEqualTheInMemoryOnesAndAreDrawn) {
  const auto root = state_dir_ / "data";
  std::filesystem::create_directories(root);
  ASSERT_TRUE(write_tube_tiff(root / "pieces.tif", true));
  struct Outcome {
    v1::ComponentList list;
    std::string csv;
    std::uint32_t six_connected_count = 0;
  };
  const auto run = [](Peer& p, std::uint32_t channel, bool six) {
    v1::ClientMessage m;
    m.set_seq(++p.seq);
    m.mutable_run_selection_components()->set_channel_index(channel);
    m.mutable_run_selection_components()->set_six_connected(six);
    EXPECT_TRUE(p.client->send(m));
    return m.seq();
  };
  const auto analyse = [&](bool streamed) -> std::optional<Outcome> {
    std::vector<std::string> args{"serve", "--data-root", root.string(), "--dataset", "pieces.tif", "--cache-mb",
                                  streamed ? "16" : "256", "--port", "0", "--bind", "127.0.0.1"};
    auto server = ServerProcess::start(FLUOCAST_BINARY, args);
    if (!server.ok()) {
      ADD_FAILURE() << server.error().message;
      return std::nullopt;
    }
    auto owner = join(**server);
    auto first = owner.until([](const v1::ServerMessage& m) { return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL; });
    if (!first) return std::nullopt;
    // No selection yet, and a channel that does not exist: errors, nothing starts.
    for (const std::uint32_t channel : {0u, 3u}) {
      run(owner, channel, false);
      auto refused = owner.until([](const v1::ServerMessage& m) { return m.has_error() || m.has_label_state(); }, 30s);
      EXPECT_TRUE(refused && refused->has_error()) << (refused ? refused->DebugString() : "timeout");
      if (refused && refused->has_error()) {
        EXPECT_EQ(refused->error().code(), "not_found");
        EXPECT_NE(refused->error().message().find(channel == 0 ? "no selection" : "no such channel"), std::string::npos);
      }
    }
    EXPECT_TRUE(owner.client->send(stroke(owner, 1, v1::BRUSH_TYPE_SELECT, 0.2, 0.8, 2, 4)));
    auto state = owner.state_of_stroke(1);
    if (!state) return std::nullopt;
    EXPECT_GT(state->selected_voxels(), 1000u);
    // The newest still before any components (with or without the selection's tint yet).
    const v1::Frame tinted = owner.last_still ? *owner.last_still : first->frame();
    Outcome out;
    // 6-connected first, then 26-connected (the set the session keeps).
    for (const bool six : {true, false}) {
      const std::uint64_t seq = run(owner, 0, six);
      auto label_state = owner.until([](const v1::ServerMessage& m) { return m.has_label_state() || m.has_error(); }, 120s);
      if (!label_state || !label_state->has_label_state()) {
        ADD_FAILURE() << (label_state ? label_state->DebugString() : "no LabelState");
        return std::nullopt;
      }
      EXPECT_EQ(label_state->label_state().kind(), v1::LABEL_SET_KIND_SELECTION_COMPONENTS);
      EXPECT_EQ(label_state->label_state().channel_index(), 0u);
      auto list = owner.until([](const v1::ServerMessage& m) { return m.has_component_list(); }, 30s);
      if (!list) return std::nullopt;
      const bool progressed = std::any_of(owner.progress.begin(), owner.progress.end(), [seq](const v1::JobProgress& p) {
        return p.kind() == "components" && p.state() == v1::JOB_STATE_DONE && p.request_seq() == seq;
      });
      EXPECT_TRUE(progressed) << "JobProgress of kind components, done";
      if (six) {
        out.six_connected_count = list->component_list().total_components();
      } else {
        out.list = list->component_list();
      }
      // Stills from here on are drawn with labels (the second run may draw the same picture, which
      // the server then does not send again).
      if (six) owner.last_still.reset();
    }
    v1::ClientMessage csv;
    csv.set_seq(++owner.seq);
    csv.mutable_request_label_csv()->set_label_set_id(out.list.label_set_id());
    csv.mutable_request_label_csv()->set_kind(v1::LABEL_CSV_KIND_COMPONENTS);
    EXPECT_TRUE(owner.client->send(csv));
    auto file = owner.until([](const v1::ServerMessage& m) { return m.has_label_csv() || m.has_error(); }, 30s);
    if (!file || !file->has_label_csv()) {
      ADD_FAILURE() << (file ? file->DebugString() : "no CSV");
      return std::nullopt;
    }
    out.csv = file->label_csv().csv();
    // The components are drawn: the still after them differs from the tinted one before.
    std::optional<v1::ServerMessage> labelled;
    if (owner.last_still) {
      labelled.emplace();
      *labelled->mutable_frame() = *owner.last_still;
    } else {
      labelled = owner.until([](const v1::ServerMessage& m) { return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL; });
    }
    EXPECT_TRUE(labelled) << "a still after the components";
    if (labelled) {
      int w = 0, h = 0, w2 = 0, h2 = 0;
      const auto before = decode_rgb(tinted.jpeg(), w, h);
      const auto after = decode_rgb(labelled->frame().jpeg(), w2, h2);
      EXPECT_EQ(before.size(), after.size());
      std::size_t changed = 0;
      for (std::size_t i = 0; i + 2 < std::min(before.size(), after.size()); i += 3) {
        const int d = std::abs(before[i] - after[i]) + std::abs(before[i + 1] - after[i + 1]) + std::abs(before[i + 2] - after[i + 2]);
        changed += d > 60 ? 1 : 0;
      }
      std::printf("[selection-components] %s: %zu of %d pixels recoloured\n", streamed ? "streamed" : "in memory", changed, w * h);
      EXPECT_GT(changed, 20u) << "the components are drawn coloured";
    }
    if (streamed) {
      // Brainbow on the streamed channel: real Brainbow tile by tile (kind BRAINBOW, issue #9 p5):
      // its labels cover exactly the foreground (the 8 pieces of the tube, each 20 voxels long)
      // and none spans two pieces.
      v1::ClientMessage brainbow;
      brainbow.set_seq(++owner.seq);
      brainbow.mutable_run_brainbow()->set_channel_index(0);
      EXPECT_TRUE(owner.client->send(brainbow));
      auto bb_state = owner.until([](const v1::ServerMessage& m) { return m.has_label_state() || m.has_error(); }, 120s);
      EXPECT_TRUE(bb_state && bb_state->has_label_state()) << (bb_state ? bb_state->DebugString() : "no LabelState");
      if (bb_state && bb_state->has_label_state()) {
        EXPECT_EQ(bb_state->label_state().kind(), v1::LABEL_SET_KIND_BRAINBOW);
        auto pieces = owner.until([](const v1::ServerMessage& m) { return m.has_component_list(); }, 30s);
        EXPECT_TRUE(pieces);
        if (pieces) {
          std::uint64_t disk = 0;
          for (int z = 0; z < 136; ++z)
            for (int y = 0; y < 256; ++y) disk += std::hypot(y - 128.0, z - 68.0) < 10.0 ? 1 : 0;
          const v1::ComponentList& l = pieces->component_list();
          EXPECT_GE(l.total_components(), 8u);
          EXPECT_EQ(l.components_size(), static_cast<int>(l.total_components()));
          std::uint64_t labelled = 0;
          for (const auto& c : l.components()) {
            labelled += c.voxels();
            EXPECT_EQ(static_cast<int>(c.bbox_min().x()) / 32, static_cast<int>(c.bbox_max().x()) / 32) << "label " << c.id();
          }
          EXPECT_EQ(labelled, 8 * 20 * disk) << "the labels cover the foreground";
          std::printf("[selection-components] Brainbow on the streamed channel: %u labels over %llu voxels\n",
                      l.total_components(), static_cast<unsigned long long>(labelled));
        }
      }
      auto metrics = http_get("127.0.0.1", (*server)->port(), "/metrics");
      EXPECT_TRUE(metrics.ok());
      if (metrics.ok()) {
        const auto at = metrics->body.find("\nfluocast_host_brick_reads_total ");
        EXPECT_NE(at, std::string::npos);
        if (at != std::string::npos) {
          EXPECT_GT(std::stoull(metrics->body.substr(at + 33)), 0u) << "the channel streams";
        }
      }
    }
    EXPECT_EQ((*server)->stop(), 0);
    return out;
  };
  auto on_disk = analyse(true);
  ASSERT_TRUE(on_disk);
  auto in_memory = analyse(false);
  ASSERT_TRUE(in_memory);
  const v1::ComponentList& a = on_disk->list;
  const v1::ComponentList& b = in_memory->list;
  std::printf("[selection-components] %u components (6-connected %u), %llu voxels, CSV %zu B\n", a.total_components(),
              on_disk->six_connected_count, static_cast<unsigned long long>(a.foreground_voxels()), on_disk->csv.size());
  EXPECT_GE(a.total_components(), 2u) << "the stroke crosses gaps between pieces";
  EXPECT_GE(on_disk->six_connected_count, a.total_components());
  EXPECT_EQ(on_disk->six_connected_count, in_memory->six_connected_count);
  ASSERT_EQ(a.total_components(), b.total_components());
  EXPECT_EQ(a.foreground_voxels(), b.foreground_voxels());
  ASSERT_EQ(a.components_size(), b.components_size());
  for (int i = 0; i < a.components_size(); ++i) {
    EXPECT_EQ(a.components(i).id(), b.components(i).id());
    EXPECT_EQ(a.components(i).voxels(), b.components(i).voxels());
    EXPECT_EQ(a.components(i).mean_intensity(), b.components(i).mean_intensity());
  }
  EXPECT_EQ(on_disk->csv, in_memory->csv) << "the same table, byte for byte";
  EXPECT_EQ(std::count(on_disk->csv.begin(), on_disk->csv.end(), '\n'), static_cast<long>(a.total_components()) + 1);
}

// CancelJob names one job: a queued stroke is cancelled while the stroke before it (same session,
// same render key) runs on to its end; the mask is the first stroke's alone.
// SPEC §6: V is modulated by the view's tone-mapping weight map. The same stroke (τ = 0.25) under
// a view luminance of 0.5 (weights 0.5 wherever something is drawn, so seeds need V > 0.5) seeds
// and grows less; back at the identity tone it selects exactly what it did before.
TEST_F(Selection, ViewToneMappingModulatesTheStroke) {
  auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
  ASSERT_TRUE(server.ok()) << server.error().message;
  auto owner = join(**server);
  ASSERT_TRUE(owner.until([](const v1::ServerMessage& m) { return m.has_frame(); }));
  auto set_luminance = [&](float luminance) {
    v1::ClientMessage m;
    m.set_seq(++owner.seq);
    *m.mutable_set_view_params()->mutable_params() = owner.welcome.scene().view();
    m.mutable_set_view_params()->mutable_params()->mutable_tone()->set_gamma(1.0f);
    m.mutable_set_view_params()->mutable_params()->mutable_tone()->set_luminance(luminance);
    ASSERT_TRUE(owner.client->send(m));
    // Applied once a frame echoes it.
    const std::uint64_t seq = owner.seq;
    ASSERT_TRUE(owner.until([&](const v1::ServerMessage& f) { return f.has_frame() && f.frame().input_seq() >= seq; }, 60s));
  };
  auto painted = [&](std::uint64_t id) {
    auto m = stroke(owner, id, v1::BRUSH_TYPE_SELECT, 0.2, 0.8);
    m.mutable_brush()->mutable_settings()->set_seed_threshold(0.25f);
    return m;
  };
  ASSERT_TRUE(owner.client->send(painted(1)));
  auto plain = owner.state_of_stroke(1);
  ASSERT_TRUE(plain);
  ASSERT_GT(plain->selected_voxels(), 0u);
  set_luminance(0.5f);
  ASSERT_TRUE(owner.client->send(painted(2)));
  auto darkened = owner.state_of_stroke(2);
  ASSERT_TRUE(darkened);
  EXPECT_LT(darkened->selected_voxels(), plain->selected_voxels());
  std::printf("selected voxels: identity tone %llu, view luminance 0.5 %llu\n",
              static_cast<unsigned long long>(plain->selected_voxels()),
              static_cast<unsigned long long>(darkened->selected_voxels()));
  set_luminance(1.0f);
  ASSERT_TRUE(owner.client->send(painted(3)));
  auto again = owner.state_of_stroke(3);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->selected_voxels(), plain->selected_voxels());
}

TEST_F(Selection, CancelJobCancelsOneStrokeAndLeavesTheOtherRunning) {
  auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
  ASSERT_TRUE(server.ok()) << server.error().message;
  auto owner = join(**server);
  ASSERT_TRUE(owner.until([](const v1::ServerMessage& m) { return m.has_frame(); }));
  auto long_stroke = [&](std::uint64_t stroke_id) {
    auto m = stroke(owner, stroke_id, v1::BRUSH_TYPE_SELECT, 0.2, 0.8, 8, 30);
    m.mutable_brush()->mutable_settings()->set_iterations(1000);
    return m;
  };
  ASSERT_TRUE(owner.client->send(long_stroke(1)));
  const auto second = long_stroke(2);
  ASSERT_TRUE(owner.client->send(second));
  auto queued = owner.until([&](const v1::ServerMessage& m) {
    return (m.has_job_progress() && m.job_progress().kind() == "stroke" && m.job_progress().request_seq() == second.seq()) ||
           m.has_error();
  }, 30s);
  ASSERT_TRUE(queued && queued->has_job_progress()) << (queued ? queued->DebugString() : "no progress");
  const std::uint64_t second_job = queued->job_progress().job_id();
  v1::ClientMessage cancel;
  cancel.set_seq(++owner.seq);
  cancel.mutable_cancel_job()->set_job_id(second_job);
  ASSERT_TRUE(owner.client->send(cancel));
  // Both ends arrive in either order: the second job's final state and the first stroke's result.
  std::optional<v1::JobProgress> second_end;
  std::optional<v1::SelectionState> first;
  auto both = owner.until([&](const v1::ServerMessage& m) {
    if (m.has_job_progress() && m.job_progress().job_id() == second_job && m.job_progress().state() != v1::JOB_STATE_QUEUED &&
        m.job_progress().state() != v1::JOB_STATE_RUNNING) {
      second_end = m.job_progress();
    }
    if (m.has_selection_state() && m.selection_state().stroke_id() == 1) first = m.selection_state();
    return (second_end && first) || m.has_error();
  });
  ASSERT_TRUE(both && !both->has_error()) << (both ? both->DebugString() : "timeout");
  EXPECT_EQ(second_end->state(), v1::JOB_STATE_CANCELLED);
  EXPECT_GT(first->selected_voxels(), 0u);
  EXPECT_EQ(first->undo_steps(), 1u);
  auto now = owner.after(v1::SelectionCommand::ACTION_QUERY);
  ASSERT_TRUE(now);
  EXPECT_EQ(now->selected_voxels(), first->selected_voxels());
  EXPECT_EQ(now->undo_steps(), 1u);  // the cancelled stroke left no step
  // A job id nobody has: not_found.
  cancel.set_seq(++owner.seq);
  cancel.mutable_cancel_job()->set_job_id(second_job + 1000);
  ASSERT_TRUE(owner.client->send(cancel));
  auto unknown = owner.error();
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->code(), "not_found");
}

TEST_F(Selection, ChannelCalculationAddsAChannelForEveryClient) {
  auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
  ASSERT_TRUE(server.ok()) << server.error().message;
  auto owner = join(**server);
  const int channels = owner.welcome.scene().channels_size();
  ASSERT_GE(channels, 2);
  v1::ClientMessage calc;
  calc.set_seq(++owner.seq);
  calc.mutable_channel_calculation()->set_op(v1::CHANNEL_OP_MIN);
  calc.mutable_channel_calculation()->set_channel_a(0);
  calc.mutable_channel_calculation()->set_channel_b(1);
  calc.mutable_channel_calculation()->set_name("colocalization");
  ASSERT_TRUE(owner.client->send(calc));
  auto state = owner.until([](const v1::ServerMessage& m) { return m.has_scene_state() || m.has_error(); });
  ASSERT_TRUE(state && state->has_scene_state()) << (state ? state->DebugString() : "timeout");
  EXPECT_EQ(state->scene_state().scene().channels_size(), channels + 1);
  ASSERT_EQ(state->scene_state().dataset().channels_size(), channels + 1);
  EXPECT_EQ(state->scene_state().dataset().channels(channels).name(), "colocalization");

  // A bad calculation changes nothing.
  calc.set_seq(++owner.seq);
  calc.mutable_channel_calculation()->set_channel_b(99);
  ASSERT_TRUE(owner.client->send(calc));
  auto error = owner.error();
  ASSERT_TRUE(error);
  EXPECT_EQ(error->code(), "not_found");
  // The new channel renders: frames keep coming.
  EXPECT_TRUE(owner.until([](const v1::ServerMessage& m) { return m.has_frame(); }, 60s));

  // The derived channel is kept in the state directory: after a restart the session has it again
  // (in the Welcome, or in the SceneState that follows once the session restored it).
  const std::string id = owner.welcome.session_id();
  const std::string token = owner.welcome.token();
  EXPECT_EQ((*server)->stop(), 0);
  auto restarted = ServerProcess::start(FLUOCAST_BINARY, serve_args(state_dir_));
  ASSERT_TRUE(restarted.ok()) << restarted.error().message;
  auto again = join(**restarted, id, token);
  ASSERT_EQ(again.welcome.session_id(), id);
  v1::DatasetInfo info = again.welcome.dataset();
  if (info.channels_size() == channels) {
    auto grown = again.until([&](const v1::ServerMessage& m) {
      return m.has_scene_state() && m.scene_state().has_dataset() && m.scene_state().dataset().channels_size() > channels;
    }, 60s);
    ASSERT_TRUE(grown) << "the derived channel was not restored";
    info = grown->scene_state().dataset();
  }
  ASSERT_EQ(info.channels_size(), channels + 1);
  EXPECT_EQ(info.channels(channels).name(), "colocalization");
  EXPECT_TRUE(again.until([](const v1::ServerMessage& m) { return m.has_frame(); }, 60s));
}

}  // namespace
}  // namespace fluocast::test
