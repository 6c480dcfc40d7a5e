#pragma once
// Shared set-up of the selection GL tests on bricked and streamed channels (issue #9 p5): render
// threads, jobs run to completion, the u16 tube fixture and strokes over it. Internal linkage:
// inline functions in one namespace, shared by the test files.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <future>
#include <memory>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "gpu/egl_context.hpp"
#include "gpu/gl.hpp"
#include "reference/render/reference_raycaster.hpp"
#include "reference/segment/synthetic_tubes.hpp"
#include "render/compute.hpp"
#include "render/default_scene.hpp"
#include "render/render_thread.hpp"
#include "segment/live_selection.hpp"
#include "segment/view_projection.hpp"

namespace fluocast::segment::selection_test {

using namespace std::chrono_literals;
using Outcome = core::Result<SelectionOutcome>;
using ImageResult = core::Result<std::shared_ptr<const render::RenderedImage>>;

constexpr std::uint64_t kKey = 7;
constexpr int kView = 64;

inline std::unique_ptr<render::RenderThread> start(render::RenderThreadOptions options) {
  options.debug_context = true;
  options.log = [](std::string_view line) {
    if (line.find("GL error") != std::string_view::npos) ADD_FAILURE() << line;
  };
  auto thread = render::RenderThread::start(options);
  if (!thread) {
    ADD_FAILURE() << "render thread did not start: " << thread.error().message;
    return nullptr;
  }
  return std::move(thread.value());
}

inline Outcome run_job(render::RenderThread& thread, std::function<render::ComputeJob(SelectionDone)> make) {
  auto promise = std::make_shared<std::promise<Outcome>>();
  auto future = promise->get_future();
  thread.submit_compute(kKey, make([promise](Outcome r) { promise->set_value(std::move(r)); }));
  if (future.wait_for(120s) != std::future_status::ready) {
    return core::make_error(core::ErrorCode::kInternal, "selection job timed out");
  }
  return future.get();
}

inline ImageResult render(render::RenderThread& thread, std::shared_ptr<const core::Timepoint> tp, const core::Scene& scene,
                   bool interactive = false) {
  auto promise = std::make_shared<std::promise<ImageResult>>();
  auto future = promise->get_future();
  render::RenderJob job;
  job.timepoint = std::move(tp);
  job.scene = scene;
  job.width = kView;
  job.height = kView;
  job.interactive = interactive;
  job.on_done = [promise](ImageResult r) { promise->set_value(std::move(r)); };
  thread.submit(kKey, std::move(job));
  if (future.wait_for(120s) != std::future_status::ready) return core::make_error(core::ErrorCode::kInternal, "timeout");
  return future.get();
}

struct Fixture {
  std::shared_ptr<core::Timepoint> tp;
  core::DatasetInfo info;
  core::Scene scene;
};

// u16 tubes along y: A lies on the x = 16 and z = 16 render-brick borders (16³ bricks) and
// crosses the y borders; B is inside other bricks.
inline Fixture make_fixture(glm::ivec3 dims) {
  using reference::Tube;
  const double ax = dims.x / 4.0, az = dims.z / 2.0;
  auto tubes = reference::make_tube_volume(
      dims, {Tube{ax, az, 4.0, 4, dims.y - 5}, Tube{dims.x * 0.7, dims.z * 0.3, 3.0, 10, dims.y - 11}}, 0.8, 0.04,
      0.03, /*sixteen_bit=*/true);
  auto volume = std::make_shared<core::Volume>(std::move(tubes.volume));
  volume->compute_range();
  Fixture f;
  f.tp = std::make_shared<core::Timepoint>();
  f.tp->channels.push_back(volume);
  f.info.dims = dims;
  f.info.channel_count = 1;
  f.info.voxel_size_um = volume->spacing_um();
  f.info.channels.resize(1);
  f.scene = render::make_default_scene(f.info, 1.0);
  f.scene.channels[0].low_threshold = 0.15f;  // the dim background is transparent: growth stops there
  return f;
}

inline StrokeSpec stroke_spec(const Fixture& f, BrushType type, double x, double z, double y0, double y1,
                       double outer_px = 9.0) {
  BrushSettings brush;
  brush.inner_radius_px = std::min(3.0, outer_px);
  brush.outer_radius_px = outer_px;
  brush.seed_threshold = 0.3;
  brush.iterations = 24;
  brush.scale_iterations_with_size = false;
  std::vector<glm::dvec3> path;
  for (int i = 0; i <= 8; ++i) path.push_back({x, y0 + (y1 - y0) * i / 8.0, z});
  StrokeSpec spec;
  spec.timepoint = f.tp;
  spec.channel = 0;
  spec.tf = f.scene.channels[0];
  spec.request = reference::stroke_over_voxels(*f.tp->channels[0], core::StandardView::kTop,
                                               core::Projection::kOrthographic, {kView, kView}, path, brush, type);
  return spec;
}

inline std::function<render::ComputeJob(SelectionDone)> stroke(StrokeSpec spec) {
  return [spec](SelectionDone done) { return make_stroke_job(spec, nullptr, std::move(done)); };
}

inline std::function<render::ComputeJob(SelectionDone)> command(const Fixture& f, MaskCommand c) {
  return [&f, c](SelectionDone done) {
    MaskCommandSpec spec;
    spec.timepoint = f.tp;
    spec.command = c;
    return make_mask_command_job(spec, std::move(done));
  };
}

inline void expect_same_mask(const SelectionOutcome& bricked, const SelectionOutcome& whole, const char* step) {
  ASSERT_TRUE(bricked.mask && whole.mask) << step;
  ASSERT_EQ(bricked.mask->dims(), whole.mask->dims()) << step;
  const std::size_t voxels = whole.mask->voxel_count();
  const std::size_t differing = reference::count_differing(*bricked.mask, *whole.mask, 1);
  const std::size_t flipped = reference::count_selection_differing(*bricked.mask, *whole.mask);
  std::printf("[bricked-selection] %-8s selected %zu / %zu, differing %zu (> 1 step), selection flips %zu\n", step,
              bricked.stats.selected_voxels, whole.stats.selected_voxels, differing, flipped);
  EXPECT_LE(differing, voxels / 1000) << step;
  EXPECT_LE(flipped, voxels / 1000) << step;
  EXPECT_EQ(bricked.undo_steps, whole.undo_steps) << step;
  EXPECT_EQ(bricked.redo_steps, whole.redo_steps) << step;
}

inline double tinted_fraction(const std::vector<std::uint8_t>& plain, const std::vector<std::uint8_t>& tinted) {
  std::size_t changed = 0;
  for (std::size_t i = 0; i + 3 < plain.size(); i += 4) {
    const int d = std::abs(plain[i] - tinted[i]) + std::abs(plain[i + 1] - tinted[i + 1]) +
                  std::abs(plain[i + 2] - tinted[i + 2]);
    changed += d > 48 ? 1 : 0;
  }
  return static_cast<double>(changed) / (plain.size() / 4);
}

}  // namespace fluocast::segment::selection_test
