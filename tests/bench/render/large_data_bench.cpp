// Large-data benchmark (issue #9 point 7): a generated 16-bit volume, rendered (1) with no GPU
// budget and (2) with the GPU budget at 1/4 of the data (bricked, LRU), measuring time to first
// frame, time until the pyramid serves interactive frames, interactive frames/s, time to a
// full-resolution still after interaction, GPU bytes held and peak RSS, as JSON (--out FILE or
// stdout). The default run is small so it stays well under 20 s on llvmpipe (the JSON records
// the size); --full runs the thesis-size case: 2048 x 2048 x 256 u16 (2 GiB).
// Each case also paints one select stroke across the view centre (issue #9 point 5: on the
// budgeted case the volume is bricked and the stroke runs over its working box) and draws the
// tinted still.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <future>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <glm/vector_relational.hpp>

#include "core/camera.hpp"
#include "render/default_scene.hpp"
#include "render/render_thread.hpp"
#include "segment/live_selection.hpp"

using namespace fluocast;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // KiB on Linux
}

// Separable blobs (cheap to generate at 1G voxels): a train of bumps per axis with empty gaps, so
// some bricks are empty under the default threshold. 12-bit values.
std::shared_ptr<core::Timepoint> generate(glm::ivec3 dims) {
  const auto bumps = [](int n, int period) {
    std::vector<float> f(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      const int phase = i % period;
      const double u = static_cast<double>(phase) / period;
      f[static_cast<std::size_t>(i)] = u < 0.6 ? static_cast<float>(std::sin(u / 0.6 * 3.14159265)) : 0.0f;
    }
    return f;
  };
  const auto fx = bumps(dims.x, 96), fy = bumps(dims.y, 80), fz = bumps(dims.z, 48);
  auto volume = std::make_shared<core::Volume>(dims, core::DataType::kU16, glm::dvec3(0.4, 0.4, 1.0));
  auto v = volume->as<std::uint16_t>();
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y) {
      const float yz = fy[static_cast<std::size_t>(y)] * fz[static_cast<std::size_t>(z)] * 4095.0f;
      const std::size_t row = volume->index(0, y, z);
      for (int x = 0; x < dims.x; ++x) v[row + static_cast<std::size_t>(x)] = static_cast<std::uint16_t>(fx[static_cast<std::size_t>(x)] * yz);
    }
  volume->compute_range();
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(std::move(volume));
  return tp;
}

using ImageResult = core::Result<std::shared_ptr<const render::RenderedImage>>;

ImageResult render(render::RenderThread& thread, const std::shared_ptr<const core::Timepoint>& tp, const core::Scene& scene,
                   int size, bool interactive) {
  auto promise = std::make_shared<std::promise<ImageResult>>();
  auto future = promise->get_future();
  render::RenderJob job;
  job.timepoint = tp;
  job.scene = scene;
  job.width = job.height = size;
  job.interactive = interactive;
  job.on_done = [promise](ImageResult r) { promise->set_value(std::move(r)); };
  thread.submit(1, std::move(job));
  return future.get();
}

struct CaseResult {
  std::string name;
  std::size_t gpu_budget_mb = 0;
  double first_frame_ms = 0, pyramid_ready_ms = -1, interactive_fps = 0, still_ms = 0;
  int interactive_level = 0, interactive_frames = 0;
  double stroke_ms = -1, tinted_first_ms = -1, tinted_still_ms = -1;  // first: includes the tint shader's compile
  std::size_t stroke_selected = 0;
  int stroke_iterations = 0;
  std::string stroke_error;  // e.g. a working box over the budget: reported, not fatal
  render::RenderStats stats;
  std::string error;
};

// One short select stroke across the centre of a top view (a stroke on the oblique still view
// sweeps a slanted cylinder through the whole depth, whose working box would be most of the volume).
core::Result<segment::SelectionOutcome> paint(render::RenderThread& thread, const std::shared_ptr<const core::Timepoint>& tp,
                                              const core::Scene& scene, int size) {
  segment::StrokeSpec spec;
  spec.timepoint = tp;
  spec.tf = scene.channels[0];
  spec.request.type = segment::BrushType::kSelect;
  spec.request.brush.inner_radius_px = 0.01 * size;
  spec.request.brush.outer_radius_px = 0.02 * size;
  spec.request.brush.seed_threshold = 0.1;
  spec.request.brush.iterations = 20;
  spec.request.brush.scale_iterations_with_size = false;
  spec.request.viewport = {size, size};
  const core::Volume& v = *tp->channels[0];
  spec.request.camera = core::standard_camera(core::StandardView::kTop, glm::dvec3(v.dims()) * v.spacing_um(), 1.0,
                                              scene.view.camera.projection);
  for (int i = 0; i <= 8; ++i) spec.request.points.push_back({{0.48 + 0.005 * i, 0.5}, 0.5});
  auto promise = std::make_shared<std::promise<core::Result<segment::SelectionOutcome>>>();
  auto future = promise->get_future();
  thread.submit_compute(1, segment::make_stroke_job(std::move(spec), nullptr, [promise](core::Result<segment::SelectionOutcome> r) {
    promise->set_value(std::move(r));
  }));
  return future.get();
}

CaseResult run_case(const std::string& name, std::size_t budget_mb, const std::shared_ptr<const core::Timepoint>& tp,
                    const core::DatasetInfo& info, int size, int frames, double seconds) {
  CaseResult r;
  r.name = name;
  r.gpu_budget_mb = budget_mb;
  render::RenderThreadOptions options;
  options.gpu_budget_mb = budget_mb;
  options.log = [](std::string_view) {};
  auto thread = render::RenderThread::start(options);
  if (!thread) {
    r.error = thread.error().message;
    return r;
  }
  core::Scene scene = render::make_default_scene(info, 1.0);
  core::orbit(scene.view.camera, 0.3, 0.5);
  scene.channels[0].low_threshold = 0.05f;
  auto start = Clock::now();
  auto first = render(*thread.value(), tp, scene, size, false);
  if (!first) {
    r.error = first.error().message;
    return r;
  }
  r.first_frame_ms = ms_since(start);
  // Interaction: orbit; the first frames may still be full resolution while the pyramid builds.
  const int interactive_size = std::max(16, size / 2);
  start = Clock::now();
  const auto deadline = start + std::chrono::duration<double>(seconds);
  Clock::time_point measured_from = start;
  int measured = 0;
  while (Clock::now() < deadline && (measured < frames || r.pyramid_ready_ms < 0)) {
    core::orbit(scene.view.camera, 0.05, 0.0);
    ++scene.revision;
    auto image = render(*thread.value(), tp, scene, interactive_size, true);
    if (!image) {
      r.error = image.error().message;
      return r;
    }
    if (image.value()->level > 0 && r.pyramid_ready_ms < 0) {
      r.pyramid_ready_ms = ms_since(start);
      measured_from = Clock::now();
      measured = 0;
      r.interactive_level = image.value()->level;
      continue;
    }
    ++measured;
  }
  const double span_s = std::chrono::duration<double>(Clock::now() - measured_from).count();
  r.interactive_frames = measured;
  r.interactive_fps = span_s > 0 ? measured / span_s : 0.0;
  core::orbit(scene.view.camera, 0.1, 0.1);
  ++scene.revision;
  start = Clock::now();
  auto still = render(*thread.value(), tp, scene, size, false);
  if (!still) {
    r.error = still.error().message;
    return r;
  }
  r.still_ms = ms_since(start);
  start = Clock::now();
  auto painted = paint(*thread.value(), tp, scene, size);
  if (painted) {
    r.stroke_ms = ms_since(start);
    r.stroke_selected = painted->stats.selected_voxels;
    r.stroke_iterations = painted->iterations;
    for (double* ms : {&r.tinted_first_ms, &r.tinted_still_ms}) {
      core::orbit(scene.view.camera, 0.05, 0.0);
      ++scene.revision;
      start = Clock::now();
      auto tinted = render(*thread.value(), tp, scene, size, false);
      if (!tinted) {
        r.error = tinted.error().message;
        return r;
      }
      *ms = ms_since(start);
    }
  } else {
    r.stroke_error = painted.error().message;
  }
  r.stats = thread.value()->stats();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path;
  glm::ivec3 dims(256, 256, 64);
  int size = 128;
  int frames = 5;
  double seconds = 4.0;
  bool full = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
      out_path = argv[++i];
    } else if (std::strcmp(argv[i], "--full") == 0) {
      full = true;
      dims = {2048, 2048, 256};
      size = 1024;
      frames = 20;
      seconds = 60.0;
    } else if (std::strcmp(argv[i], "--dims") == 0 && i + 1 < argc) {
      if (std::sscanf(argv[++i], "%dx%dx%d", &dims.x, &dims.y, &dims.z) != 3 || glm::any(glm::lessThan(dims, glm::ivec3(2))) ||
          glm::any(glm::greaterThan(dims, glm::ivec3(8192)))) {
        std::cerr << "large_data_bench: --dims wants XxYxZ, each 2..8192\n";
        return 2;
      }
    } else if (std::strcmp(argv[i], "--size") == 0 && i + 1 < argc) {
      size = std::clamp(std::atoi(argv[++i]), 16, 4096);
    } else if (std::strcmp(argv[i], "--frames") == 0 && i + 1 < argc) {
      frames = std::max(1, std::atoi(argv[++i]));
    } else if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else {
      std::cerr << "usage: large_data_bench [--full] [--dims XxYxZ] [--size N] [--frames N] [--seconds S] [--out FILE]\n";
      return 2;
    }
  }
  const auto generate_start = Clock::now();
  std::shared_ptr<const core::Timepoint> tp = generate(dims);
  const double generate_ms = ms_since(generate_start);
  core::DatasetInfo info;
  info.name = "generated";
  info.dims = dims;
  info.channel_count = 1;
  info.timepoint_count = 1;
  info.type = core::DataType::kU16;
  info.voxel_size_um = tp->channels[0]->spacing_um();
  info.channels.resize(1);
  const std::size_t data_bytes = tp->channels[0]->byte_size();
  const std::size_t quarter_mb = std::max<std::size_t>(1, data_bytes / 4 / (1024 * 1024));
  std::vector<CaseResult> results;
  results.push_back(run_case("no_budget", 0, tp, info, size, frames, seconds));
  results.push_back(run_case("gpu_budget_quarter", quarter_mb, tp, info, size, frames, seconds));

  std::ostringstream j;
  j << "{\n  \"benchmark\": \"large_data\",\n  \"full\": " << (full ? "true" : "false") << ",\n";
  j << "  \"volume\": {\"dims\": [" << dims.x << ", " << dims.y << ", " << dims.z << "], \"dtype\": \"u16\", \"bytes\": "
    << data_bytes << ", \"generate_ms\": " << generate_ms << "},\n";
  j << "  \"image\": {\"still\": " << size << ", \"interactive\": " << std::max(16, size / 2) << "},\n";
  j << "  \"host_budget\": \"not enforced: the generated volume is one in-memory timepoint (per-brick host streaming is not implemented)\",\n";
  j << "  \"cases\": [";
  for (std::size_t i = 0; i < results.size(); ++i) {
    const CaseResult& r = results[i];
    const auto& s = r.stats;
    j << (i ? ",\n" : "\n") << "    {\"name\": \"" << r.name << "\", \"gpu_budget_mb\": " << r.gpu_budget_mb
      << ", \"first_frame_ms\": " << r.first_frame_ms << ", \"pyramid_ready_ms\": " << r.pyramid_ready_ms
      << ", \"interactive_fps\": " << r.interactive_fps << ", \"interactive_frames\": " << r.interactive_frames
      << ", \"interactive_level\": " << r.interactive_level << ", \"still_ms\": " << r.still_ms
      << ", \"stroke_ms\": " << r.stroke_ms << ", \"stroke_selected_voxels\": " << r.stroke_selected
      << ", \"stroke_iterations\": " << r.stroke_iterations << ", \"tinted_first_ms\": " << r.tinted_first_ms
      << ", \"tinted_still_ms\": " << r.tinted_still_ms
      << ", \"stroke_error\": \"" << r.stroke_error << "\""
      << ", \"bricked_frames\": " << s.bricked_frames << ", \"brick_uploads\": " << s.brick_uploads
      << ", \"brick_evictions\": " << s.brick_evictions << ", \"bricks_culled\": " << s.bricks_culled
      << ", \"gpu_bytes_textures\": " << s.texture_bytes << ", \"gpu_bytes_bricks_peak\": " << s.brick_peak_bytes
      << ", \"gpu_bytes_resident_end\": " << s.brick_bytes + s.texture_bytes
      << ", \"gl_errors\": " << s.gl_errors << ", \"error\": \"" << r.error << "\"}";
  }
  j << "\n  ],\n  \"peak_rss_mb\": " << peak_rss_mb() << "\n}\n";
  if (out_path.empty()) {
    std::cout << j.str();
  } else {
    std::ofstream(out_path) << j.str();
    std::cout << j.str();
  }
  for (const auto& r : results) {
    if (!r.error.empty()) return 1;
  }
  return 0;
}
