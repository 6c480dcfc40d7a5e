// Paint selection on bricked volumes (issue #9 point 5): the same strokes through the render
// thread's compute jobs on a volume forced into many small render bricks and on the whole volume
// give the same masks (select over a tube lying on brick borders, append, erase, undo, redo), the
// tinted bricked frames equal the tinted whole-volume frames, no whole-volume texture is used on
// the bricked side, and a stroke whose working box exceeds the GPU budget is refused clearly with
// the selection unchanged.
#include "selection_gl_fixture.hpp"

namespace fluocast::segment {
namespace {

using namespace selection_test;

TEST(BrickedSelection, StrokesEqualTheWholeVolumeAndTintTheBrickedFrames) {
  render::RenderThreadOptions bricked_options;
  bricked_options.brick_size = 16;  // 64x64x32 -> 4 x 4 x 2 render bricks
  auto bricked = start(bricked_options);
  auto whole = start({});
  ASSERT_TRUE(bricked && whole);
  const Fixture f = make_fixture({64, 64, 32});
  const std::shared_ptr<const core::Timepoint> tp = f.tp;

  core::Scene dvr = f.scene;
  core::orbit(dvr.view.camera, 0.4, 0.5);
  core::Scene mip = dvr;
  mip.view.mode = core::RenderMode::kMip;
  auto plain = render(*whole, tp, dvr);
  ASSERT_TRUE(plain.ok()) << plain.error().message;

  const double ax = 16.0, az = 16.0, bx = 64 * 0.7, bz = 32 * 0.3;
  struct Step {
    const char* name;
    std::function<render::ComputeJob(SelectionDone)> job;
  };
  const std::vector<Step> steps = {
      {"select", stroke(stroke_spec(f, BrushType::kSelect, ax, az, 6.0, 58.0))},
      {"append", stroke(stroke_spec(f, BrushType::kAppend, bx, bz, 14.0, 50.0))},
      {"erase", stroke(stroke_spec(f, BrushType::kErase, ax, az, 20.0, 36.0))},
      {"undo", command(f, MaskCommand::kUndo)},
      {"redo", command(f, MaskCommand::kRedo)},
      {"undo2", command(f, MaskCommand::kUndo)},
  };
  for (const Step& step : steps) {
    auto b = run_job(*bricked, step.job);
    auto w = run_job(*whole, step.job);
    ASSERT_TRUE(b.ok()) << step.name << ": " << b.error().message;
    ASSERT_TRUE(w.ok()) << step.name << ": " << w.error().message;
    expect_same_mask(*b, *w, step.name);
    if (std::string(step.name) == "select") {
      EXPECT_GT(w->stats.selected_voxels, 1000u) << "the stroke selects tube A";
      // Tube A spans render bricks in x, y and z: the selection crosses their borders.
      EXPECT_LT(b->stats.bbox_lo.x, 16);
      EXPECT_GE(b->stats.bbox_hi.x, 16);
      EXPECT_LT(b->stats.bbox_lo.z, 16);
      EXPECT_GE(b->stats.bbox_hi.z, 16);
      EXPECT_LT(b->stats.bbox_lo.y, 16);
      EXPECT_GE(b->stats.bbox_hi.y, 48);
    }
  }

  // Tinted frames (the selection of tube A + B after the last undo): bricked == whole.
  for (const core::Scene* scene : {&dvr, &mip}) {
    auto b = render(*bricked, tp, *scene);
    auto w = render(*whole, tp, *scene);
    ASSERT_TRUE(b.ok()) << b.error().message;
    ASSERT_TRUE(w.ok()) << w.error().message;
    const auto diff = reference::compare_rgba8(b.value()->rgba, w.value()->rgba);
    const double tinted = tinted_fraction(plain.value()->rgba, w.value()->rgba);
    std::printf("[bricked-selection] %s tinted frame: psnr %.1f dB mean_abs %.3f max_abs %.0f over8 %.4f\n",
                scene->view.mode == core::RenderMode::kMip ? "mip" : "dvr", diff.psnr_db, diff.mean_abs, diff.max_abs,
                diff.fraction_over);
    EXPECT_GE(diff.psnr_db, 40.0);
    EXPECT_LE(diff.fraction_over, 0.002);
    if (scene == &dvr) {
      std::printf("[bricked-selection] tinted pixels %.3f\n", tinted);
      EXPECT_GT(tinted, 0.01) << "the selection shows in the frame";
    }
  }
  const auto s = bricked->stats();
  EXPECT_GE(s.bricked_frames, 2u);
  EXPECT_EQ(s.texture_bytes, 0u) << "no whole-volume texture on the bricked side";
  EXPECT_EQ(s.gl_errors, 0u);
  EXPECT_EQ(whole->stats().bricked_frames, 0u);
}

// 160x160x32 u16 (1.6 MiB) under a 1 MiB budget is bricked by the budget. A stroke over the whole
// view needs a working box of the whole volume (about 5.6 MiB with its scratch): refused, nothing
// changes. A small stroke fits, and the frames after it keep to the budget.
TEST(BrickedSelection, WorkingBoxOverTheBudgetIsRefused) {
  render::RenderThreadOptions options;
  options.gpu_budget_mb = 1;
  auto thread = start(options);
  ASSERT_TRUE(thread);
  const Fixture f = make_fixture({160, 160, 32});
  const std::shared_ptr<const core::Timepoint> tp = f.tp;
  auto first = render(*thread, tp, f.scene);
  ASSERT_TRUE(first.ok()) << first.error().message;
  ASSERT_GE(thread->stats().bricked_frames, 1u) << "the budget bricks the volume";

  auto big = run_job(*thread, stroke(stroke_spec(f, BrushType::kSelect, 80.0, 16.0, 0.0, 159.0, 200.0)));
  ASSERT_FALSE(big.ok());
  EXPECT_EQ(big.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(big.error().message.find("working box"), std::string::npos) << big.error().message;
  EXPECT_NE(big.error().message.find("--gpu-budget-mb"), std::string::npos) << big.error().message;
  auto query = run_job(*thread, command(f, MaskCommand::kQuery));
  ASSERT_TRUE(query.ok()) << query.error().message;
  EXPECT_EQ(query->stats.selected_voxels, 0u);
  EXPECT_EQ(query->undo_steps, 0u);

  auto small = run_job(*thread, stroke(stroke_spec(f, BrushType::kSelect, 40.0, 16.0, 75.0, 76.0, 2.0)));
  ASSERT_TRUE(small.ok()) << small.error().message;
  EXPECT_GT(small->stats.selected_voxels, 0u);
  auto after = render(*thread, tp, f.scene);
  ASSERT_TRUE(after.ok()) << after.error().message;
  const auto s = thread->stats();
  std::printf("[bricked-selection] budget: bricks %zu B (peak %zu B), over budget %llu\n", s.brick_bytes,
              s.brick_peak_bytes, static_cast<unsigned long long>(s.brick_over_budget));
  EXPECT_LE(s.brick_bytes, std::size_t{1} << 20);
  EXPECT_LE(s.brick_peak_bytes, std::size_t{1} << 20);
  EXPECT_EQ(s.brick_over_budget, 0u);
  EXPECT_EQ(s.texture_bytes, 0u);
  EXPECT_EQ(s.gl_errors, 0u);
}


// Interactive frames draw a coarse pyramid level; a bricked selection (full resolution) is drawn
// there as a box-averaged copy: in bricks when the level is bricked (forced bricks), as a whole
// texture when the level fits the budget (4 MiB budget, 256x256x40 u16 base of 5 MiB).
TEST(BrickedSelection, InteractiveLevelsShowTheSelection) {
  struct Case {
    const char* name;
    render::RenderThreadOptions options;
    glm::ivec3 dims;
    double y0, y1, outer_px;  // the stroke along tube A: fractions of the height, outer radius
    double zoom_out;          // view height / the default's: several voxels per pixel
  };
  render::RenderThreadOptions forced;
  forced.brick_size = 16;
  forced.multiresolution_min_voxels = 0;
  render::RenderThreadOptions budget;
  budget.gpu_budget_mb = 4;
  budget.multiresolution_min_voxels = 0;
  for (const Case& c : {Case{"forced_bricks", forced, {64, 64, 32}, 0.1, 0.9, 9.0, 3.0},
                        Case{"budget", budget, {256, 256, 40}, 0.38, 0.62, 3.0, 1.0}}) {
    auto thread = start(c.options);
    ASSERT_TRUE(thread);
    const Fixture f = make_fixture(c.dims);
    const std::shared_ptr<const core::Timepoint> tp = f.tp;
    core::Scene view = f.scene;
    view.view.camera.ortho_height_um *= c.zoom_out;  // a coarse level matches the pixel footprint
    std::shared_ptr<const render::RenderedImage> plain;
    for (int i = 0; i < 200 && !(plain && plain->level > 0); ++i) {
      ++view.revision;
      auto image = render(*thread, tp, view, true);
      ASSERT_TRUE(image.ok()) << image.error().message;
      plain = image.value();
      if (plain->level == 0) std::this_thread::sleep_for(20ms);
    }
    ASSERT_TRUE(plain && plain->level > 0) << c.name << ": the pyramid never served a frame";
    auto done = run_job(*thread, stroke(stroke_spec(f, BrushType::kSelect, c.dims.x / 4.0, c.dims.z / 2.0,
                                                    c.dims.y * c.y0, c.dims.y * c.y1, c.outer_px)));
    ASSERT_TRUE(done.ok()) << done.error().message;
    ASSERT_GT(done->stats.selected_voxels, 0u);
    ++view.revision;
    auto tinted = render(*thread, tp, view, true);
    ASSERT_TRUE(tinted.ok()) << tinted.error().message;
    const double fraction = tinted_fraction(plain->rgba, tinted.value()->rgba);
    std::printf("[bricked-selection] %s: interactive level %d, tinted pixels %.3f\n", c.name, tinted.value()->level,
                fraction);
    EXPECT_EQ(tinted.value()->level, plain->level) << c.name;
    EXPECT_GT(fraction * kView * kView, 8.0) << c.name << ": the selection shows at the coarse level";
    EXPECT_EQ(thread->stats().gl_errors, 0u);
  }
}

// A volume wider than GL_MAX_3D_TEXTURE_SIZE has no whole texture at all: a stroke on a tube in its
// last brick selects it, the frame shows the tint, and nothing needed a texture over the limit.
TEST(BrickedSelection, VolumeOverTheTextureLimit) {
  GLint max_size = 0;
  {
    auto context = gpu::EglContext::create({});
    ASSERT_TRUE(context.ok()) << context.error().message;
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max_size);
  }
  ASSERT_GT(max_size, 0);
  if (max_size > 4096) GTEST_SKIP() << "a volume over this GPU's " << max_size << " limit is too large for a unit test";
  auto thread = start({});
  ASSERT_TRUE(thread);
  const glm::ivec3 dims{max_size + 8, 16, 16};
  using reference::Tube;
  const double tube_x = dims.x - 6.0;
  auto tubes = reference::make_tube_volume(dims, {Tube{tube_x, 8.0, 3.0, 2, 13}}, 0.8, 0.04, 0.03, true);
  auto volume = std::make_shared<core::Volume>(std::move(tubes.volume));
  volume->compute_range();
  Fixture f;
  f.tp = std::make_shared<core::Timepoint>();
  f.tp->channels.push_back(volume);
  f.info.dims = dims;
  f.info.channel_count = 1;
  f.info.channels.resize(1);
  f.scene = render::make_default_scene(f.info, 1.0);
  f.scene.channels[0].low_threshold = 0.15f;
  // Look at the far end of the volume: 32 µm of it fill the view.
  const VolumeFrame frame{dims, volume->spacing_um()};
  f.scene.view.camera.target = frame.voxel_center({dims.x - 16, 8, 8});
  f.scene.view.camera.ortho_height_um = 32.0;
  const std::shared_ptr<const core::Timepoint> tp = f.tp;
  auto plain = render(*thread, tp, f.scene);
  ASSERT_TRUE(plain.ok()) << plain.error().message;

  StrokeSpec spec;
  spec.timepoint = f.tp;
  spec.tf = f.scene.channels[0];
  spec.request.type = BrushType::kSelect;
  spec.request.brush.inner_radius_px = 3.0;
  spec.request.brush.outer_radius_px = 10.0;
  spec.request.brush.seed_threshold = 0.3;
  spec.request.brush.iterations = 16;
  spec.request.brush.scale_iterations_with_size = false;
  spec.request.viewport = {kView, kView};
  spec.request.camera = f.scene.view.camera;
  const ViewProjection view(spec.request.camera, spec.request.viewport);
  for (int y = 3; y <= 12; ++y) {
    auto px = view.to_pixel(frame.voxel_center({static_cast<int>(tube_x), y, 8}));
    ASSERT_TRUE(px);
    spec.request.points.push_back({{px->x / kView, px->y / kView}, 0.5});
  }
  auto done = run_job(*thread, stroke(spec));
  ASSERT_TRUE(done.ok()) << done.error().message;
  EXPECT_GT(done->stats.selected_voxels, 100u);
  EXPECT_GE(done->stats.bbox_lo.x, dims.x - 12) << "only the tube at the far end";
  const std::size_t truth = static_cast<std::size_t>(
      std::count_if(tubes.truth[0].as<const std::uint8_t>().begin(), tubes.truth[0].as<const std::uint8_t>().end(),
                    [](std::uint8_t v) { return v >= 128; }));
  std::printf("[bricked-selection] over the %d texture limit: selected %zu of the tube's %zu voxels\n", max_size,
              done->stats.selected_voxels, truth);
  EXPECT_GE(reference::selected_fraction(*done->mask, tubes.truth[0]), 0.8);
  auto tinted = render(*thread, tp, f.scene);
  ASSERT_TRUE(tinted.ok()) << tinted.error().message;
  EXPECT_GT(tinted_fraction(plain.value()->rgba, tinted.value()->rgba), 0.01);
  const auto s = thread->stats();
  EXPECT_EQ(s.texture_bytes, 0u);
  EXPECT_GE(s.bricked_frames, 2u);
  EXPECT_EQ(s.gl_errors, 0u);
}

}  // namespace
}  // namespace fluocast::segment
