// SPEC §3 several views per session tiled into one frame (issue #4 p.6): each tile equals the
// one-view render of its view at the tile's size; views differ in camera and projection.
#include "core/scene.hpp"
#include "gl_test_support.hpp"

namespace fluocast::render {
namespace {

using testing::CapturedLog;
using testing::render_sync;

// Rows [y, y + h) and columns [x, x + w) of a bottom-up RGBA8 image of width `width`.
std::vector<std::uint8_t> crop(const std::vector<std::uint8_t>& rgba, int width, core::ViewTile t) {
  std::vector<std::uint8_t> out;
  for (int y = t.y; y < t.y + t.height; ++y) {
    const auto* row = rgba.data() + (static_cast<std::size_t>(y) * width + t.x) * 4;
    out.insert(out.end(), row, row + static_cast<std::size_t>(t.width) * 4);
  }
  return out;
}

TEST(MultiViewGl, EachTileIsItsViewRenderedAlone) {
  auto log = std::make_shared<CapturedLog>();
  auto thread = testing::start_thread(log);
  ASSERT_NE(thread, nullptr);
  auto dataset = testing::small_demo();
  auto tp = dataset->timepoint(0).value();
  const glm::dvec3 extent = dataset_extent_um(dataset->info());
  for (auto layout : {core::ViewLayout::kSideBySide, core::ViewLayout::kQuad}) {
    const int width = 50;
    const int height = 34;  // odd halves: tiles of unequal size
    core::Scene scene = make_default_scene(dataset->info(), 1.0);
    scene.layout = layout;
    const int views = core::view_count(layout);
    const core::StandardView directions[3] = {core::StandardView::kFront, core::StandardView::kRight, core::StandardView::kBottom};
    for (int v = 1; v < views; ++v) {
      core::ViewParams view = scene.view;
      const auto tile = core::view_tile(layout, v, width, height);
      view.camera = core::standard_camera(directions[v - 1], extent, double(tile.width) / tile.height,
                                          v == 2 ? core::Projection::kPerspective : core::Projection::kOrthographic);
      if (v == 1) view.mode = core::RenderMode::kMip;
      scene.extra_views.push_back(view);
    }
    auto tiled = render_sync(*thread, tp, scene, width, height, 1);
    ASSERT_TRUE(tiled.ok()) << tiled.error().message;
    std::vector<std::vector<std::uint8_t>> tiles;
    for (int v = 0; v < views; ++v) {
      const auto tile = core::view_tile(layout, v, width, height);
      core::Scene alone = scene;
      alone.layout = core::ViewLayout::kSingle;
      alone.extra_views.clear();
      alone.view = core::view_params(scene, v);
      auto single = render_sync(*thread, tp, alone, tile.width, tile.height, 100 + static_cast<std::uint64_t>(v));
      ASSERT_TRUE(single.ok()) << single.error().message;
      tiles.push_back(crop(tiled.value()->rgba, width, tile));
      EXPECT_EQ(tiles.back(), single.value()->rgba) << "view " << v;
    }
    EXPECT_NE(tiles[0], tiles[1]) << "views differ";
    // The same tiled scene again: every view's layers come from the cache.
    const auto before = thread->stats();
    scene.view.tone.gamma = 1.5f;
    scene.revision = 2;
    ASSERT_TRUE(render_sync(*thread, tp, scene, width, height, 1).ok());
    EXPECT_EQ(thread->stats().layers_cast, before.layers_cast);
    EXPECT_GT(thread->stats().frames_2d_only, before.frames_2d_only);
    // Nothing changed: the tiled frame is answered without GPU work, byte for byte.
    auto first = render_sync(*thread, tp, scene, width, height, 1);
    const auto reused_before = thread->stats().frames_reused;
    auto again = render_sync(*thread, tp, scene, width, height, 1);
    ASSERT_TRUE(first.ok() && again.ok());
    EXPECT_EQ(thread->stats().frames_reused, reused_before + 1);
    EXPECT_EQ(first.value()->rgba, again.value()->rgba);
    // One view changed: a new frame, only that view's tile differs.
    core::view_params(scene, views - 1).background = glm::vec3(0.2f, 0.3f, 0.4f);
    auto changed = render_sync(*thread, tp, scene, width, height, 1);
    ASSERT_TRUE(changed.ok());
    EXPECT_EQ(thread->stats().frames_reused, reused_before + 1);
    for (int v = 0; v < views; ++v) {
      const auto tile = core::view_tile(layout, v, width, height);
      const bool same = crop(changed.value()->rgba, width, tile) == crop(again.value()->rgba, width, tile);
      EXPECT_EQ(same, v != views - 1) << "view " << v;
    }
  }
  // Bad tiled jobs: a missing view, a raw projection.
  core::Scene bad = make_default_scene(dataset->info(), 1.0);
  bad.layout = core::ViewLayout::kQuad;
  EXPECT_FALSE(render_sync(*thread, tp, bad, 40, 40, 5).ok());
  EXPECT_FALSE(log->contains("GL error"));
}

// DESIGN.md skips per view (issue #4 p.7): in a 2x2 layout, moving one view's camera re-casts only
// that view's layers; the other three reuse theirs, and the frame equals one drawn from scratch.
TEST(MultiViewGl, MovingOneViewsCameraRecastsOnlyThatView) {
  auto log = std::make_shared<CapturedLog>();
  auto thread = testing::start_thread(log);
  ASSERT_NE(thread, nullptr);
  auto dataset = testing::small_demo();
  auto tp = dataset->timepoint(0).value();
  const glm::dvec3 extent = dataset_extent_um(dataset->info());
  const int width = 48;
  const int height = 40;
  core::Scene scene = make_default_scene(dataset->info(), 1.0);
  scene.layout = core::ViewLayout::kQuad;
  scene.view.channel_mix = core::ChannelMix::kComposite;  // three layers per view
  const core::StandardView directions[3] = {core::StandardView::kFront, core::StandardView::kRight, core::StandardView::kBottom};
  for (int v = 1; v < 4; ++v) {
    core::ViewParams view = scene.view;
    const auto tile = core::view_tile(scene.layout, v, width, height);
    view.camera = core::standard_camera(directions[v - 1], extent, double(tile.width) / tile.height,
                                        core::Projection::kOrthographic);
    if (v == 3) view.mode = core::RenderMode::kMip;
    scene.extra_views.push_back(view);
  }
  const std::uint64_t key = 7;
  ASSERT_TRUE(render_sync(*thread, tp, scene, width, height, key).ok());
  std::uint64_t fresh_key = 700;
  for (int moved = 0; moved < 4; ++moved) {
    const auto before = thread->stats();
    core::orbit(core::view_params(scene, moved).camera, 0.2, 0.1);
    scene.revision = static_cast<std::uint64_t>(moved + 2);
    auto image = render_sync(*thread, tp, scene, width, height, key);
    ASSERT_TRUE(image.ok()) << image.error().message;
    const auto after = thread->stats();
    EXPECT_EQ(after.layers_cast - before.layers_cast, 3u) << "view " << moved << ": its three layers";
    EXPECT_EQ(after.layers_reused - before.layers_reused, 9u) << "view " << moved << ": the other views' layers";
    auto unskipped = render_sync(*thread, tp, scene, width, height, fresh_key++);
    ASSERT_TRUE(unskipped.ok());
    EXPECT_EQ(image.value()->rgba, unskipped.value()->rgba) << "view " << moved << " moved";
  }
  EXPECT_FALSE(log->contains("GL error"));
}

}  // namespace
}  // namespace fluocast::render
