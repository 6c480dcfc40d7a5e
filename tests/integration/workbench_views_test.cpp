// The workbench's output of what the user sees (issue #7 p2, p4), through the real binary on
// llvmpipe: PNG stills, movie frames and an independent view's frames show the session's
// selection tint (they render under other keys and borrow the session's overlays), and in a
// side-by-side layout the probe answers for the view under the cursor while a still is of the
// whole layout or of one view alone.
#include <cmath>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "expect_join.hpp"
#include "image_decode.hpp"
#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
using namespace std::chrono_literals;

using Rgb = RgbImage;

// The first PNG stored in a zip of PNG frames (the movie writer stores them uncompressed).
std::string first_png_in_zip(const std::string& zip) {
  const std::string signature("\x89PNG\r\n\x1a\n", 8);
  const auto start = zip.find(signature);
  if (start == std::string::npos) return {};
  const auto end = zip.find("IEND", start);
  if (end == std::string::npos) return {};
  return zip.substr(start, end + 8 - start);  // chunk type + CRC
}

// Columns [x0, x0 + width) of `image`.
Rgb crop_columns(const Rgb& image, int x0, int width) {
  Rgb out;
  out.width = width;
  out.height = image.height;
  for (int y = 0; y < image.height; ++y) {
    const auto* row = &image.px[(static_cast<std::size_t>(y) * image.width + x0) * 3];
    out.px.insert(out.px.end(), row, row + static_cast<std::size_t>(width) * 3);
  }
  return out;
}

class WorkbenchViews : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ::setenv("PATH", "/usr/bin:/bin", 1);  // no ffmpeg: movies are zips of PNGs
    auto server = ServerProcess::start(FLUOCAST_BINARY, {"serve", "--demo", "--demo-size", "48x48x16", "--port", "0",
                                                         "--bind", "127.0.0.1"});
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(*server).release();
  }
  static void TearDownTestSuite() {
    if (server_ != nullptr) {
      EXPECT_EQ(server_->stop(), 0);
    }
    delete server_;
    server_ = nullptr;
  }

  void join(int width, int height) {
    ASSERT_NE(server_, nullptr);
    joined_ = expect_join(server_->port(), {"", "", width, height, "workbench-views"});
    ASSERT_NE(joined_.client, nullptr);
  }

  // Receives until `match`, acknowledging frames and keeping the newest one.
  std::optional<v1::ServerMessage> until(const std::function<bool(const v1::ServerMessage&)>& match,
                                         std::chrono::milliseconds timeout = 90s) {
    auto note = [this](const v1::ServerMessage& m) {
      if (m.has_frame()) {
        joined_.client->send(make_frame_ack(++seq_, m.frame()));
        last_frame_ = m.frame();
      }
      if (m.has_scene_state()) scene_ = m.scene_state().scene();
    };
    auto m = joined_.client->receive_until(
        [&](const v1::ServerMessage& msg) {
          if (match(msg)) return true;
          note(msg);
          return false;
        },
        timeout);
    if (m) note(*m);
    return m;
  }

  // The next frame drawn at the still tier (the full-quality picture of the current scene).
  std::optional<Rgb> next_still_frame() {
    auto f = until([](const v1::ServerMessage& m) { return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL; });
    if (!f) return std::nullopt;
    return decode_frame_rgb(f->frame());
  }

  bool send(v1::ClientMessage m) {
    m.set_seq(++seq_);
    return joined_.client->send(m);
  }

  std::string fetch(const std::string& url) {
    auto got = http_get("127.0.0.1", server_->port(), url);
    EXPECT_TRUE(got.ok());
    if (!got.ok()) return {};
    EXPECT_EQ(got->status, 200);
    return got->body;
  }

  std::optional<Rgb> still(int width, int height, bool single_view = false, std::uint32_t view_id = 0) {
    v1::ClientMessage m;
    auto* r = m.mutable_request_still();
    r->set_width(static_cast<std::uint32_t>(width));
    r->set_height(static_cast<std::uint32_t>(height));
    r->set_single_view(single_view);
    r->set_view_id(view_id);
    if (!send(m)) return std::nullopt;
    auto s = until([](const v1::ServerMessage& msg) { return msg.has_still() || msg.has_error(); });
    if (!s || !s->has_still()) {
      ADD_FAILURE() << "no still: " << (s ? s->DebugString() : "timeout");
      return std::nullopt;
    }
    return decode_png_rgb(fetch(s->still().download_url()));
  }

  // The first frame of a one-frame rotation movie (frame 0 = the current camera).
  std::optional<Rgb> movie_frame(int width, int height, bool single_view = false, std::uint32_t view_id = 0) {
    v1::ClientMessage m;
    auto* e = m.mutable_export_movie();
    e->set_kind(v1::MOVIE_KIND_ROTATION);
    e->set_degrees(90.0f);
    e->set_frames(1);
    e->set_fps(10.0f);
    e->set_width(static_cast<std::uint32_t>(width));
    e->set_height(static_cast<std::uint32_t>(height));
    e->set_format(v1::MOVIE_FORMAT_ZIP);
    e->set_single_view(single_view);
    e->set_view_id(view_id);
    if (!send(m)) return std::nullopt;
    auto ready = until([](const v1::ServerMessage& msg) { return msg.has_movie_ready() || msg.has_error(); }, 120s);
    if (!ready || !ready->has_movie_ready()) {
      ADD_FAILURE() << "no movie: " << (ready ? ready->DebugString() : "timeout");
      return std::nullopt;
    }
    return decode_png_rgb(first_png_in_zip(fetch(ready->movie_ready().download_url())));
  }

  std::optional<v1::ProbeResult> probe(std::uint32_t view_id, float x, float y, v1::Error* error = nullptr) {
    v1::ClientMessage m;
    m.mutable_probe()->set_view_id(view_id);
    m.mutable_probe()->set_x(x);
    m.mutable_probe()->set_y(y);
    if (!send(m)) return std::nullopt;
    auto r = until([](const v1::ServerMessage& msg) { return msg.has_probe_result() || msg.has_error(); }, 30s);
    if (r && r->has_error() && error != nullptr) *error = r->error();
    if (!r || !r->has_probe_result()) return std::nullopt;
    return r->probe_result();
  }

  static ServerProcess* server_;
  JoinedClient joined_;
  std::uint64_t seq_ = 10;
  std::optional<v1::Frame> last_frame_;
  v1::Scene scene_;
};

ServerProcess* WorkbenchViews::server_ = nullptr;

v1::ClientMessage select_stroke(const v1::Camera& camera, int view) {
  StrokeSpec spec;
  spec.stroke_id = 1;
  spec.view = view;
  return make_stroke(spec, camera);
}

TEST_F(WorkbenchViews, StillsMoviesAndIndependentViewsShowTheSelectionTint) {
  constexpr int kSize = 64;
  join(kSize, kSize);
  const auto plain_frame = next_still_frame();
  ASSERT_TRUE(plain_frame && plain_frame->width == kSize);
  const auto plain_still = still(kSize, kSize);
  ASSERT_TRUE(plain_still && plain_still->width == kSize && plain_still->height == kSize);

  ASSERT_TRUE(send(select_stroke(joined_.welcome.scene().view().camera(), kSize)));
  auto state = until([](const v1::ServerMessage& m) { return m.has_selection_state() || m.has_error(); });
  ASSERT_TRUE(state && state->has_selection_state()) << (state ? state->DebugString() : "timeout");
  ASSERT_GT(state->selection_state().selected_voxels(), 0u);
  const auto tinted_frame = next_still_frame();
  ASSERT_TRUE(tinted_frame);
  // The region the session's own frame tints.
  const auto tinted = changed_pixels(*plain_frame, *tinted_frame);
  ASSERT_GT(tinted.size(), static_cast<std::size_t>(kSize * kSize / 100)) << "the shared frame shows the tint";

  const auto tinted_still = still(kSize, kSize);
  ASSERT_TRUE(tinted_still && tinted_still->px.size() == plain_still->px.size());
  EXPECT_GT(changed_pixels(*plain_still, *tinted_still).size(), static_cast<std::size_t>(kSize * kSize / 100))
      << "the still differs from the same render without the mask";
  const double still_vs_frame = mean_distance(*tinted_still, *tinted_frame, tinted);
  const double plain_vs_frame = mean_distance(*plain_still, *tinted_frame, tinted);
  EXPECT_LT(still_vs_frame, 30.0) << "in the tinted region the still looks like the session's frame";
  EXPECT_GT(plain_vs_frame, 2.0 * still_vs_frame + 30.0);

  const auto movie = movie_frame(kSize, kSize);
  ASSERT_TRUE(movie && movie->px.size() == tinted_still->px.size());
  EXPECT_LT(mean_distance(*movie, *tinted_still, tinted), 4.0) << "movie frame 0 = the still, tint included";

  // Looking around independently: the own view's frames (another render key) keep the tint.
  v1::ClientMessage go;
  go.mutable_set_follow()->set_independent(true);
  ASSERT_TRUE(send(go));
  auto presence = until([](const v1::ServerMessage& m) { return m.has_presence() || m.has_error(); }, 30s);
  ASSERT_TRUE(presence && presence->has_presence());
  const auto own = next_still_frame();
  ASSERT_TRUE(own && own->px.size() == tinted_frame->px.size());
  EXPECT_LT(mean_distance(*own, *tinted_frame, tinted), 30.0) << "the independent view shows the tint";
  EXPECT_GT(changed_pixels(*plain_frame, *own).size(), tinted.size() / 2);
}

TEST_F(WorkbenchViews, SideBySideProbesTheViewUnderTheCursorAndStillsOneViewOrAll) {
  join(128, 64);  // two 64 x 64 tiles
  ASSERT_TRUE(next_still_frame());
  v1::ClientMessage layout;
  layout.mutable_set_view_layout()->set_layout(v1::VIEW_LAYOUT_SIDE_BY_SIDE);
  ASSERT_TRUE(send(layout));
  ASSERT_TRUE(until([](const v1::ServerMessage& m) {
    return m.has_scene_state() && m.scene_state().scene().layout() == v1::VIEW_LAYOUT_SIDE_BY_SIDE;
  }));
  ASSERT_EQ(scene_.extra_views_size(), 1);
  const v1::Camera right_camera = scene_.extra_views(0).camera();
  const auto tiled = next_still_frame();
  ASSERT_TRUE(tiled);

  const auto in_right = probe(1, 0.35f, 0.55f);
  const auto in_left = probe(0, 0.35f, 0.55f);
  ASSERT_TRUE(in_right && in_left);
  EXPECT_EQ(in_right->view_id(), 1u);
  ASSERT_TRUE(in_right->hit() && in_left->hit()) << "the demo's middle is bright from every side";
  const auto& r = in_right->position_um();
  const auto& l = in_left->position_um();
  EXPECT_GT(std::abs(r.x() - l.x()) + std::abs(r.y() - l.y()) + std::abs(r.z() - l.z()), 0.5)
      << "the two views look from different directions";
  v1::Error error;
  EXPECT_FALSE(probe(2, 0.5f, 0.5f, &error));
  EXPECT_EQ(error.code(), "not_found");

  // Stills: the whole layout as seen, and the right view alone (= the layout's right half).
  const auto whole = still(128, 64);
  ASSERT_TRUE(whole && whole->width == 128 && whole->height == 64);
  const auto right_alone = still(64, 64, true, 1);
  ASSERT_TRUE(right_alone && right_alone->width == 64 && right_alone->height == 64);
  const Rgb right_half = crop_columns(*whole, 64, 64);
  std::vector<std::size_t> all(64 * 64);
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  EXPECT_LT(mean_distance(*right_alone, right_half, all), 2.0) << "view 1 alone = the layout's right tile";
  EXPECT_GT(mean_distance(crop_columns(*whole, 0, 64), right_half, all), 5.0) << "the two tiles differ";
  const auto right_movie = movie_frame(64, 64, true, 1);
  ASSERT_TRUE(right_movie && right_movie->width == 64 && right_movie->height == 64);
  EXPECT_LT(mean_distance(*right_movie, *right_alone, all), 2.0) << "a movie of view 1 alone starts with its still";
  const auto whole_movie = movie_frame(128, 64);
  ASSERT_TRUE(whole_movie && whole_movie->width == 128);
  EXPECT_LT(mean_distance(crop_columns(*whole_movie, 64, 64), right_half, all), 2.0) << "a movie of the layout";

  // The same probe in a single view with view 1's camera at the tile's size gives the same answer.
  v1::ClientMessage single;
  single.mutable_set_view_layout()->set_layout(v1::VIEW_LAYOUT_SINGLE);
  ASSERT_TRUE(send(single));
  v1::ClientMessage camera;
  *camera.mutable_camera() = right_camera;
  camera.mutable_camera()->set_view_id(0);
  ASSERT_TRUE(send(camera));
  v1::ClientMessage viewport;
  viewport.mutable_viewport()->set_width(64);
  viewport.mutable_viewport()->set_height(64);
  ASSERT_TRUE(send(viewport));
  ASSERT_TRUE(until([](const v1::ServerMessage& m) {
    return m.has_frame() && m.frame().tier() == v1::QUALITY_TIER_STILL && m.frame().width() == 64;
  }));
  ASSERT_EQ(scene_.layout(), v1::VIEW_LAYOUT_SINGLE);
  const auto alone = probe(0, 0.35f, 0.55f);
  ASSERT_TRUE(alone);
  const auto& a = alone->position_um();
  EXPECT_NEAR(a.x(), r.x(), 1e-3);
  EXPECT_NEAR(a.y(), r.y(), 1e-3);
  EXPECT_NEAR(a.z(), r.z(), 1e-3);
  ASSERT_EQ(alone->values_size(), in_right->values_size());
  for (int c = 0; c < alone->values_size(); ++c) EXPECT_NEAR(alone->values(c).raw(), in_right->values(c).raw(), 1e-6);
  const auto single_still = still(64, 64);
  ASSERT_TRUE(single_still);
  EXPECT_LT(mean_distance(*single_still, *right_alone, all), 2.0) << "the single-view still of that camera";
}

}  // namespace
}  // namespace fluocast::test
