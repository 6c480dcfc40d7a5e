// Large data end to end (issue #9): the real binary serving a 20 MiB TIFF stack under a 16 MiB
// host timepoint cache, a 4 MiB streamed-brick cache and a 16 MiB GPU budget, so the stack is
// streamed from disk and drawn in bricks. A second server holds the same stack in memory, whole.
// Over the WebSocket: frames arrive, moving the camera shows a coarser pyramid level (in the shared
// view and in an independent one) and the still refines to level 0; /metrics shows every budget held; stills, probes and paint strokes of the
// streamed server match the in-memory server's.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/volume.hpp"
#include "expect_join.hpp"
#include "image_decode.hpp"
#include "io/tiff_writer.hpp"
#include "metrics_page.hpp"
#include "noting_client.hpp"
#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr glm::ivec3 kDims{256, 256, 160};  // u16: 20 MiB, over --cache-mb 16
constexpr int kView = 64;
constexpr std::size_t kMiB = std::size_t{1} << 20;

// Bright balls of different intensities in a dark volume: most bricks are empty (culled).
core::Volume make_stack() {
  core::Volume v(kDims, core::DataType::kU16, {0.5, 0.5, 1.0});
  auto data = v.as<std::uint16_t>();
  struct Ball { glm::vec3 centre; float radius; int value; };
  const Ball balls[] = {{{128, 128, 80}, 40, 52000}, {{60, 70, 40}, 24, 30000}, {{200, 190, 120}, 28, 41000}};
  for (int z = 0; z < kDims.z; ++z)
    for (int y = 0; y < kDims.y; ++y)
      for (int x = 0; x < kDims.x; ++x) {
        int value = 0;
        for (const Ball& b : balls) {
          const glm::vec3 d = glm::vec3(x, y, z) - b.centre;
          const float r2 = glm::dot(d, d);
          if (r2 < b.radius * b.radius) value = std::max(value, b.value - static_cast<int>(std::sqrt(r2) * 300.0f));
        }
        data[v.index(x, y, z)] = static_cast<std::uint16_t>(value);
      }
  v.compute_range();
  return v;
}

std::vector<std::string> serve_args(const fs::path& root, std::vector<std::string> extra) {
  std::vector<std::string> args{"serve", "--data-root", root.string(), "--dataset", "stack.tif", "--port", "0",
                                "--bind", "127.0.0.1", "--still-delay-ms", "50"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

double psnr(const RgbImage& a, const RgbImage& b) {
  double sum = 0;
  for (std::size_t i = 0; i < a.px.size(); ++i) {
    const double d = static_cast<double>(a.px[i]) - static_cast<double>(b.px[i]);
    sum += d * d;
  }
  const double mse = sum / static_cast<double>(a.px.size());
  return mse == 0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 / mse);
}

// A joined client that acknowledges every frame and keeps the newest.
struct Peer : NotingClient<Peer> {
  std::optional<v1::Frame> last_frame;
  void note(const v1::ServerMessage& m) {
    ack(m);
    if (m.has_frame()) last_frame = m.frame();
  }
};

Peer join(const ServerProcess& server) {
  Peer p;
  static_cast<JoinedClient&>(p) = expect_join(server.port(), {"", "", kView, kView, "large-data-test"});
  return p;
}

class LargeData : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::path(FLUOCAST_TEST_TMP) / ("large-data-" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    ASSERT_TRUE(io::write_tiff(root_ / "stack.tif", make_stack()).ok());
    auto streamed = ServerProcess::start(
        FLUOCAST_BINARY, serve_args(root_, {"--cache-mb", "16", "--brick-cache-mb", "4", "--gpu-budget-mb", "16"}));
    ASSERT_TRUE(streamed.ok()) << streamed.error().message;
    streamed_ = std::move(*streamed).release();
    auto whole = ServerProcess::start(FLUOCAST_BINARY, serve_args(root_, {"--cache-mb", "256"}));
    ASSERT_TRUE(whole.ok()) << whole.error().message;
    whole_ = std::move(*whole).release();
  }
  static void TearDownTestSuite() {
    for (ServerProcess** server : {&streamed_, &whole_}) {
      if (*server != nullptr) {
        EXPECT_EQ((*server)->stop(), 0);
      }
      delete *server;
      *server = nullptr;
    }
    fs::remove_all(root_);
  }
  void SetUp() override {
    ASSERT_NE(streamed_, nullptr);
    ASSERT_NE(whole_, nullptr);
  }

  static std::map<std::string, double> metrics(const ServerProcess& server) {
    auto got = get_metrics(server.port());
    EXPECT_TRUE(got.ok()) << (got.ok() ? "" : got.error().message);
    return got.ok() ? *got : std::map<std::string, double>{};
  }

  static inline ServerProcess* streamed_ = nullptr;
  static inline ServerProcess* whole_ = nullptr;
  static inline fs::path root_;
};

TEST_F(LargeData, MovingShowsACoarseLevelTheStillRefinesAndEveryBudgetHolds) {
  Peer p = join(*streamed_);
  ASSERT_NE(p.client, nullptr);
  EXPECT_EQ(p.welcome.dataset().size_z(), static_cast<std::uint32_t>(kDims.z));
  auto first = p.until([](const v1::ServerMessage& m) { return m.has_frame(); });
  ASSERT_TRUE(first) << "no first frame";
  const RgbImage first_image = decode_frame_rgb(first->frame());
  int bright = 0;
  for (std::uint8_t v : first_image.px) bright += v > 40 ? 1 : 0;
  EXPECT_GT(bright, 30) << "the first frame shows the balls";

  // Turn the camera until an interactive frame comes from a coarser level (the pyramid is built
  // in the background after the open, so the first moves may still be at level 0).
  std::uint32_t coarsest = 0;
  const auto deadline = std::chrono::steady_clock::now() + 90s;
  double yaw = 0.0;
  while (coarsest == 0 && std::chrono::steady_clock::now() < deadline) {
    yaw += 0.15;
    ASSERT_TRUE(p.client->send(make_turned_camera(++p.seq, p.welcome.scene().view().camera(), yaw)));
    auto frame = p.until([](const v1::ServerMessage& m) { return m.has_frame(); }, 30s);
    ASSERT_TRUE(frame) << "no frame after a camera move";
    if (frame->frame().tier() == v1::QUALITY_TIER_INTERACTIVE) coarsest = std::max(coarsest, frame->frame().resolution_level());
  }
  EXPECT_GE(coarsest, 1u) << "interactive frames of a streamed stack come from a coarser level";
  // Left alone, the view refines: a still at full resolution.
  auto still = p.until([](const v1::ServerMessage& m) {
    return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL;
  });
  ASSERT_TRUE(still) << "no still after the moves";
  EXPECT_EQ(still->frame().resolution_level(), 0u);

  // Looking around on its own (an independent view), the client also moves on a coarse level and
  // its frames say so.
  v1::ClientMessage follow;
  follow.set_seq(++p.seq);
  follow.mutable_set_follow()->set_independent(true);
  ASSERT_TRUE(p.client->send(follow));
  std::uint32_t own_coarsest = 0;
  for (int move = 0; move < 20 && own_coarsest == 0; ++move) {
    yaw += 0.15;
    ASSERT_TRUE(p.client->send(make_turned_camera(++p.seq, p.welcome.scene().view().camera(), yaw)));
    auto frame = p.until([](const v1::ServerMessage& m) { return m.has_frame(); }, 30s);
    ASSERT_TRUE(frame) << "no frame after a camera move of the independent view";
    if (frame->frame().tier() == v1::QUALITY_TIER_INTERACTIVE) own_coarsest = frame->frame().resolution_level();
  }
  EXPECT_GE(own_coarsest, 1u) << "an independent view's interactive frames come from a coarser level";
  auto own_still = p.until([](const v1::ServerMessage& m) {
    return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL;
  });
  ASSERT_TRUE(own_still) << "no still of the independent view";
  EXPECT_EQ(own_still->frame().resolution_level(), 0u);

  auto m = metrics(*streamed_);
  RecordProperty("coarsest_level", std::to_string(coarsest));
  for (const char* name : {"fluocast_host_brick_reads_total", "fluocast_host_brick_peak_bytes", "fluocast_gpu_brick_peak_bytes",
                           "fluocast_gpu_texture_bytes", "fluocast_timepoint_cache_bytes", "fluocast_bricks_culled_total",
                           "fluocast_coarse_frames_total"}) {
    RecordProperty(name, std::to_string(m[name]));
  }
  EXPECT_GT(m["fluocast_host_brick_reads_total"], 0) << "bricks were read from disk";
  EXPECT_EQ(m["fluocast_host_brick_read_errors_total"], 0);
  EXPECT_GT(m["fluocast_host_brick_peak_bytes"], 0);
  EXPECT_LE(m["fluocast_host_brick_peak_bytes"], 4.0 * kMiB) << "--brick-cache-mb 4";
  EXPECT_GT(m["fluocast_gpu_brick_peak_bytes"], 0);
  EXPECT_LE(m["fluocast_gpu_brick_peak_bytes"], 16.0 * kMiB) << "--gpu-budget-mb 16";
  // Only coarse pyramid levels are whole textures: they are kept within half the brick cache.
  EXPECT_LE(m["fluocast_gpu_texture_bytes"], 2.0 * kMiB) << "the full-resolution stack is never a whole texture";
  EXPECT_LE(m["fluocast_timepoint_cache_bytes"], 16.0 * kMiB) << "--cache-mb 16";
  EXPECT_EQ(m["fluocast_timepoint_cache_budget_bytes"], 16.0 * kMiB);
  EXPECT_GT(m["fluocast_bricked_frames_total"], 0);
  EXPECT_GT(m["fluocast_bricks_culled_total"], 0) << "empty bricks between the balls are skipped";
  EXPECT_GT(m["fluocast_coarse_frames_total"], 0);

  // The in-memory server holds the stack as one texture and draws it whole.
  Peer w = join(*whole_);
  ASSERT_TRUE(w.until([](const v1::ServerMessage& msg) { return msg.has_frame(); })) << "no frame from the whole server";
  auto mw = metrics(*whole_);
  EXPECT_EQ(mw["fluocast_host_brick_reads_total"], 0);
  EXPECT_GE(mw["fluocast_gpu_texture_bytes"], static_cast<double>(kDims.x) * kDims.y * kDims.z * 2);
  EXPECT_EQ(mw["fluocast_bricked_frames_total"], 0);
}

TEST_F(LargeData, StillsProbesAndStrokesMatchTheInMemoryServer) {
  Peer s = join(*streamed_);
  Peer w = join(*whole_);
  ASSERT_NE(s.client, nullptr);
  ASSERT_NE(w.client, nullptr);
  // Same dataset, same default scene: the same camera.
  ASSERT_EQ(s.welcome.scene().view().camera().SerializeAsString(), w.welcome.scene().view().camera().SerializeAsString());

  // A lossless still of each (the streamed one drawn in bricks from disk).
  std::vector<RgbImage> stills;
  for (Peer* p : {&s, &w}) {
    v1::ClientMessage m;
    m.set_seq(++p->seq);
    m.mutable_request_still()->set_width(96);
    m.mutable_request_still()->set_height(96);
    m.mutable_request_still()->set_format(v1::IMAGE_FORMAT_PNG);
    ASSERT_TRUE(p->client->send(m));
    auto still = p->until([](const v1::ServerMessage& msg) { return msg.has_still() || msg.has_error(); });
    ASSERT_TRUE(still);
    ASSERT_TRUE(still->has_still()) << still->DebugString();
    const ServerProcess& server = p == &s ? *streamed_ : *whole_;
    auto png = http_get("127.0.0.1", server.port(), still->still().download_url());
    ASSERT_TRUE(png.ok());
    ASSERT_EQ(png->status, 200);
    stills.push_back(decode_png_rgb(png->body));
    ASSERT_EQ(stills.back().width, 96);
  }
  const double still_psnr = psnr(stills[0], stills[1]);
  RecordProperty("still_psnr_db", std::to_string(still_psnr));
  EXPECT_GT(still_psnr, 40.0) << "the bricked, streamed still matches the whole one";

  // Probes through the centre and an edge: the same voxel and values.
  for (const auto& [x, y] : {std::pair{0.5f, 0.5f}, std::pair{0.3f, 0.35f}, std::pair{0.05f, 0.05f}}) {
    std::vector<v1::ProbeResult> results;
    for (Peer* p : {&s, &w}) {
      v1::ClientMessage m;
      m.set_seq(++p->seq);
      m.mutable_probe()->set_x(x);
      m.mutable_probe()->set_y(y);
      ASSERT_TRUE(p->client->send(m));
      auto r = p->until([](const v1::ServerMessage& msg) { return msg.has_probe_result() || msg.has_error(); });
      ASSERT_TRUE(r);
      ASSERT_TRUE(r->has_probe_result()) << r->DebugString();
      results.push_back(r->probe_result());
    }
    SCOPED_TRACE("probe at " + std::to_string(x) + ", " + std::to_string(y));
    EXPECT_EQ(results[0].hit(), results[1].hit());
    EXPECT_EQ(results[0].voxel_x(), results[1].voxel_x());
    EXPECT_EQ(results[0].voxel_y(), results[1].voxel_y());
    EXPECT_EQ(results[0].voxel_z(), results[1].voxel_z());
    ASSERT_EQ(results[0].values_size(), results[1].values_size());
    for (int c = 0; c < results[0].values_size(); ++c) {
      EXPECT_EQ(results[0].values(c).SerializeAsString(), results[1].values(c).SerializeAsString());
    }
    if (x == 0.5f) {
      EXPECT_TRUE(results[0].hit()) << "the centre ball is under the cursor";
    }
  }

  // The same select stroke on each: the same selection, voxel for voxel counted.
  std::vector<v1::SelectionState> states;
  for (Peer* p : {&s, &w}) {
    // Small: a stroke's working box (the whole depth under it) must fit half the GPU budget.
    const v1::ClientMessage m = make_stroke({++p->seq, 7, v1::BRUSH_TYPE_SELECT, 0.48, 0.51, 7, 2, 5, kView},
                                            p->welcome.scene().view().camera());
    ASSERT_TRUE(p->client->send(m));
    auto state = p->until([](const v1::ServerMessage& msg) {
      return (msg.has_selection_state() && msg.selection_state().stroke_id() == 7) || msg.has_error();
    });
    ASSERT_TRUE(state);
    ASSERT_TRUE(state->has_selection_state()) << state->DebugString();
    states.push_back(state->selection_state());
  }
  RecordProperty("selected_voxels", std::to_string(states[0].selected_voxels()));
  EXPECT_GT(states[0].selected_voxels(), 100u) << "the stroke selected part of the centre ball";
  EXPECT_EQ(states[0].selected_voxels(), states[1].selected_voxels());
  EXPECT_NEAR(states[0].mean_intensity(), states[1].mean_intensity(), 1e-9);
  EXPECT_EQ(states[0].bbox_lo().SerializeAsString(), states[1].bbox_lo().SerializeAsString());
  EXPECT_EQ(states[0].bbox_hi().SerializeAsString(), states[1].bbox_hi().SerializeAsString());
}

}  // namespace
}  // namespace fluocast::test
