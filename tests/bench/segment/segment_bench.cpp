// segment_bench: speed and accuracy of the GPU paint selection (SPEC §6, issue #6 item 9).
// Per cubic region size n (the stroke's outer region covers the whole n³ volume):
//   - seed pass time, diffusion iterations/s and effective voxels/s (listed voxels × iterations/s;
//     settled bricks are skipped) on the GPU: Jacobi, in place, Jacobi without skipping,
//   - a typical default-brush stroke and a long seed growth, with and without settled-brick skipping,
//   - stroke-to-mask latency: begin → iterations → combine → read back + statistics,
//   - the same diffusion on the CPU twin with all hardware threads (the straightforward
//     multithreaded implementation), iterations/s and voxels/s,
//   - the typical stroke on the CPU twin too (seed pass + the same iterations, all threads),
//   - accuracy: voxels where the GPU mask differs from the twin's (any / by > 1 u8 step / selection),
//   - a streamed channel's selection (issue #9 p5): a sparse mask of 128 painted 32³ bricks on a
//     1024x1024x64 grid saved and read back (.fsm) and exported as TIFF plane by plane, beside
//     the whole-mask export of the same voxels.
// Usage: segment_bench [--sizes 64,128,256] [--growth-sizes 64,128] [--iterations N] [--out file.json]
//                      [--shader-dir DIR] [--full]
// --full: sizes 64,128,256 and growth sizes 64,128 (the table; minutes on llvmpipe).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gpu/egl_context.hpp"
#include "reference/segment/paint_reference.hpp"
#include "reference/segment/synthetic_tubes.hpp"
#include "io/tiff_writer.hpp"
#include "segment/brush_engine.hpp"
#include "segment/mask_stats.hpp"
#include "segment/selection_export.hpp"
#include "segment/sparse_mask.hpp"
#include "segment/sparse_mask_file.hpp"

namespace {

using namespace fluocast;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Issue #9 p5: persistence and export of a streamed channel's sparse selection. Returns a JSON object.
std::string streamed_selection_json(const std::string& folder) {
  const glm::ivec3 dims{1024, 1024, 64};
  const glm::ivec3 lo{256, 384, 0};
  const glm::ivec3 size{256, 256, 64};  // 8 x 8 x 2 sparse bricks
  core::Volume box(size, core::DataType::kU8, {0.5, 0.5, 1.0});
  auto v = box.as<std::uint8_t>();
  for (int z = 0; z < size.z; ++z)
    for (int y = 0; y < size.y; ++y)
      for (int x = 0; x < size.x; ++x) {
        const int cx = x % 64 - 32, cy = y % 64 - 32, cz = z % 48 - 24;
        v[box.index(x, y, z)] = cx * cx + cy * cy + cz * cz < 24 * 24 ? 255 : 0;
      }
  auto empty = std::make_shared<const segment::SparseMask>(dims, glm::dvec3{0.5, 0.5, 1.0});
  auto mask = empty->with_region(box, nullptr, lo, lo, size, false).value();
  const auto streamed = segment::sparse_mask_volume(mask);
  const std::string fsm = folder + "/segment_bench_selection.fsm";
  const std::string tif = folder + "/segment_bench_selection.tif";
  const std::string dense_tif = folder + "/segment_bench_selection_dense.tif";
  auto t0 = Clock::now();
  const bool saved = segment::write_sparse_mask(fsm, *mask).ok();
  const double save_s = seconds_since(t0);
  const auto fsm_bytes = saved ? std::filesystem::file_size(fsm) : 0;
  t0 = Clock::now();
  auto loaded = segment::read_sparse_mask(fsm, dims, std::size_t{256} << 20);
  const double load_s = seconds_since(t0);
  t0 = Clock::now();
  const bool exported = segment::write_selection_tiff(tif, *streamed).ok();
  const double export_s = seconds_since(t0);
  const auto tif_bytes = exported ? std::filesystem::file_size(tif) : 0;
  // The whole-mask export of the same voxels (what an in-memory channel did before): 2 x 64 MiB.
  t0 = Clock::now();
  const core::Volume dense = segment::dense_of(*mask);
  const auto binary = segment::binarize_mask(dense).value();
  const bool dense_ok = io::write_tiff(dense_tif, binary).ok();
  const double dense_s = seconds_since(t0);
  const bool same = exported && dense_ok && std::filesystem::file_size(dense_tif) == tif_bytes;
  std::error_code ec;
  for (const auto& p : {fsm, tif, dense_tif}) std::filesystem::remove(p, ec);
  char line[1024];
  std::snprintf(line, sizeof line,
                "{\"grid\": \"1024x1024x64\", \"painted_bricks\": %zu, \"mask_bytes\": %zu, \"dense_mask_bytes\": %zu, "
                "\"save_fsm_s\": %.4f, \"fsm_bytes\": %ju, \"load_fsm_s\": %.4f, \"loaded_identical\": %s, "
                "\"export_tiff_plane_by_plane_s\": %.4f, \"export_held_bytes\": %zu, \"tiff_bytes\": %ju, "
                "\"export_whole_mask_s\": %.4f, \"export_whole_mask_held_bytes\": %zu, \"same_size_file\": %s}",
                mask->allocated_bricks(), mask->bytes(), dense.byte_size(), save_s, static_cast<std::uintmax_t>(fsm_bytes),
                load_s, loaded && (*loaded)->count_changed(*mask) == 0 ? "true" : "false", export_s,
                static_cast<std::size_t>(dims.x) * dims.y, static_cast<std::uintmax_t>(tif_bytes), dense_s,
                2 * dense.byte_size(), same ? "true" : "false");
  std::printf("streamed selection: %s\n", line);
  return line;
}

struct Options {
  std::vector<int> sizes{64, 128};
  int iterations = 8;
  std::string out = "segment_bench.json";
  std::string shader_dir;  // dev override (compare shader variants without rebuilding)
  std::vector<int> growth_sizes;  // sizes that also run the long seed-growth scenario
};

bool parse(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--full") {
      o.sizes = {64, 128, 256};
      o.growth_sizes = {64, 128};
      continue;
    }
    if (i + 1 >= argc) return false;
    const std::string v = argv[++i];
    if (a == "--sizes" || a == "--growth-sizes") {
      auto& list = a == "--sizes" ? o.sizes : o.growth_sizes;
      list.clear();
      std::stringstream ss(v);
      std::string part;
      while (std::getline(ss, part, ',')) {
        const int n = std::atoi(part.c_str());
        if (n < 8 || n > 1024) return false;
        list.push_back(n);
      }
    } else if (a == "--iterations") {
      o.iterations = std::atoi(v.c_str());
      if (o.iterations < 1 || o.iterations > segment::kMaxIterations) return false;
    } else if (a == "--out") {
      o.out = v;
    } else if (a == "--shader-dir") {
      o.shader_dir = v;
    } else {
      return false;
    }
  }
  return !o.sizes.empty();
}

struct GpuRun {
  double seed_ms = 0.0;
  double diffuse_s = 0.0;
  double finish_ms = 0.0;
  double total_ms = 0.0;
  int iterations = 0;
  std::size_t active_voxels = 0;
  core::Volume mask;
};

GpuRun run_gpu(segment::BrushEngine& engine, const segment::ChannelTexture& channel, segment::MaskVolume& mask,
               const segment::StrokeRequest& stroke) {
  GpuRun r;
  glFinish();
  const auto t0 = Clock::now();
  auto job = engine.begin_stroke(mask, channel, {}, stroke);
  if (!job) {
    std::fprintf(stderr, "stroke failed: %s\n", job.error().message.c_str());
    std::exit(1);
  }
  glFinish();
  r.seed_ms = seconds_since(t0) * 1e3;
  const auto t1 = Clock::now();
  while (!job->done()) {
    if (!job->run(4)) std::exit(1);
  }
  glFinish();
  r.diffuse_s = seconds_since(t1);
  r.iterations = job->progress().iterations_done;
  const auto t2 = Clock::now();
  auto result = job->finish();
  if (!result) std::exit(1);
  r.finish_ms = seconds_since(t2) * 1e3;
  r.total_ms = seconds_since(t0) * 1e3;
  r.active_voxels = result->active_bricks * 512;
  r.mask = mask.host();
  return r;
}

// Batch growth from one seed at the end of tube A, n iterations: the front travels the tube, and
// behind and ahead of it bricks settle — the case settled-brick skipping is for.
double growth_seconds(segment::BrushEngine& engine, const segment::ChannelTexture& channel, segment::MaskVolume& mask,
                      int n, int& iterations) {
  segment::SeedGrowthRequest g;
  g.brush.seed_threshold = 0.3;
  g.brush.iterations = n;
  g.seeds = {{static_cast<int>(n * 0.3), 0, n / 2}};
  glFinish();
  const auto t0 = Clock::now();
  auto job = engine.begin_seed_growth(mask, channel, {}, g);
  if (!job) std::exit(1);
  while (!job->done()) {
    if (!job->run(8)) std::exit(1);
  }
  iterations = job->progress().iterations_done;
  if (!job->finish()) std::exit(1);
  return seconds_since(t0);
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  if (!parse(argc, argv, options)) {
    std::fprintf(stderr, "usage: segment_bench [--sizes 64,128,256] [--growth-sizes 64,128] [--iterations N] [--full] [--out file.json]\n");
    return 2;
  }
  auto ctx = gpu::EglContext::create();
  if (!ctx) {
    std::fprintf(stderr, "no GL context: %s\n", ctx.error().message.c_str());
    return 1;
  }
  gpu::ShaderLibrary shaders(options.shader_dir);
  // Convergence checks off so every run does the same number of iterations.
  auto jacobi = segment::BrushEngine::create(shaders, {segment::DiffusionUpdate::kJacobi, false, true});
  auto in_place = segment::BrushEngine::create(shaders, {segment::DiffusionUpdate::kInPlace, false, true});
  auto no_skip = segment::BrushEngine::create(shaders, {segment::DiffusionUpdate::kJacobi, false, false});
  if (!jacobi || !in_place || !no_skip) {
    std::fprintf(stderr, "engine: %s\n", (!jacobi ? jacobi.error() : in_place.error()).message.c_str());
    return 1;
  }
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // Fixed cost of one iteration (dispatch, barriers, counter clear): one 8³ brick, 64 iterations.
  double per_iteration_overhead_ms = 0.0;
  {
    const auto tiny = reference::make_tube_volume({8, 8, 8}, {{4, 4, 2, 0, 7}});
    auto channel = segment::ChannelTexture::upload(tiny.volume);
    auto mask = segment::MaskVolume::create(channel->frame());
    segment::BrushSettings b;
    b.iterations = 64;
    b.scale_iterations_with_size = false;
    const auto stroke = reference::stroke_over_voxels(tiny.volume, core::StandardView::kTop,
                                                      core::Projection::kOrthographic, {64, 64}, {{4, 4, 4}}, b);
    run_gpu(**no_skip, *channel, *mask, stroke);
    const GpuRun r = run_gpu(**no_skip, *channel, *mask, stroke);
    per_iteration_overhead_ms = r.diffuse_s * 1e3 / r.iterations;
    std::printf("per-iteration fixed cost (one brick): %.3f ms\n", per_iteration_overhead_ms);
  }
  std::ostringstream json;
  json << "{\n  \"benchmark\": \"segment\",\n  \"renderer\": \"" << (*ctx)->info().renderer << "\",\n"
       << "  \"cpu_threads\": " << threads << ",\n  \"per_iteration_fixed_cost_ms\": " << per_iteration_overhead_ms
       << ",\n  \"iterations\": " << options.iterations << ",\n  \"regions\": [";
  bool first = true;
  for (int n : options.sizes) {
    const glm::ivec3 dims{n};
    // Tubes across the region with noisy dim background; the soft value falloff keeps most voxels
    // active (g > 0), the worst case for the diffusion loop.
    const auto tubes = reference::make_tube_volume(
        dims, {{n * 0.3, n * 0.5, n / 16.0 + 1, 0, n - 1}, {n * 0.7, n * 0.5, n / 16.0 + 1, 0, n - 1}}, 0.8, 0.1, 0.05);
    segment::BrushSettings brush;
    brush.inner_radius_px = 6;
    brush.outer_radius_px = 2048;  // the outer region is the whole volume
    brush.seed_threshold = 0.3;
    brush.value_falloff = 0.2;
    brush.three_sigma_cutoff = false;
    brush.iterations = options.iterations;
    brush.scale_iterations_with_size = false;
    const auto stroke = reference::stroke_over_voxels(tubes.volume, core::StandardView::kTop,
                                                      core::Projection::kOrthographic, {256, 256},
                                                      {{n * 0.3, 0.0, n * 0.5}, {n * 0.3, n - 1.0, n * 0.5}}, brush);
    auto channel = segment::ChannelTexture::upload(tubes.volume);
    if (!channel) return 1;
    auto mask = segment::MaskVolume::create(channel->frame());
    if (!mask) return 1;
    run_gpu(**jacobi, *channel, *mask, stroke);  // warm-up: shader compile, allocations
    const GpuRun gj = run_gpu(**jacobi, *channel, *mask, stroke);
    const GpuRun gi = run_gpu(**in_place, *channel, *mask, stroke);

    // A typical interactive stroke: FluoRender's default brush (r1 10 px, r2 30 px, N = 10 scaled
    // with the brush) dragged along tube A on a 512² view: only the bricks under it run.
    segment::BrushSettings typical_brush;
    typical_brush.seed_threshold = 0.3;
    const auto typical_stroke = reference::stroke_over_voxels(
        tubes.volume, core::StandardView::kTop, core::Projection::kOrthographic, {512, 512},
        {{n * 0.3, n * 0.4, n * 0.5}, {n * 0.3, n * 0.6, n * 0.5}}, typical_brush);
    const GpuRun typical = run_gpu(**jacobi, *channel, *mask, typical_stroke);
    const GpuRun typical_no_skip = run_gpu(**no_skip, *channel, *mask, typical_stroke);
    const GpuRun gn = run_gpu(**no_skip, *channel, *mask, stroke);

    // Growth runs on a cleaner copy (dim background below the 3σ cut-off, g = 0 there), as with
    // FluoRender's default falloff on real data; only for sizes listed in --growth-sizes.
    int growth_iterations = 0;
    double growth_skip_s = 0.0;
    double growth_no_skip_s = 0.0;
    if (std::find(options.growth_sizes.begin(), options.growth_sizes.end(), n) != options.growth_sizes.end()) {
      const auto clean = reference::make_tube_volume(
          dims, {{n * 0.3, n * 0.5, n / 16.0 + 1, 0, n - 1}, {n * 0.7, n * 0.5, n / 16.0 + 1, 0, n - 1}}, 0.8, 0.04, 0.03);
      auto clean_channel = segment::ChannelTexture::upload(clean.volume);
      if (!clean_channel) return 1;
      growth_skip_s = growth_seconds(**jacobi, *clean_channel, *mask, n, growth_iterations);
      growth_no_skip_s = growth_seconds(**no_skip, *clean_channel, *mask, n, growth_iterations);
      std::printf("%4d^3: seed growth along a tube, %d iterations: %.2f s with settled-brick skipping, %.2f s without\n",
                n, growth_iterations, growth_skip_s, growth_no_skip_s);
    }

    const core::Volume empty(dims, core::DataType::kU8, tubes.volume.spacing_um());
    const auto field = reference::stroke_field(tubes.volume, {}, stroke);
    core::Volume cpu_mask = empty;
    {
      auto v = cpu_mask.as<std::uint8_t>();
      for (std::size_t i = 0; i < v.size(); ++i) v[i] = field.seed[i] ? 255 : 0;
    }
    const auto tc = Clock::now();
    const auto run = reference::diffuse(cpu_mask, field, options.iterations, threads);
    const double cpu_s = seconds_since(tc);

    // The typical stroke on the CPU twin from the same (empty) mask, all threads.
    const core::Volume cpu_before(dims, core::DataType::kU8, tubes.volume.spacing_um());
    const auto tt = Clock::now();
    auto cpu_typical = reference::paint_stroke(tubes.volume, {}, typical_stroke, cpu_before, threads);
    const double cpu_typical_ms = seconds_since(tt) * 1e3;
    if (!cpu_typical) return 1;
    const double cpu_typical_differ =
        static_cast<double>(reference::count_selection_differing(typical.mask, cpu_typical->mask));

    const std::size_t voxels = tubes.volume.voxel_count();
    const std::size_t differ = reference::count_differing(gj.mask, cpu_mask, 0);
    const std::size_t differ1 = reference::count_differing(gj.mask, cpu_mask, 1);
    const std::size_t sel = reference::count_selection_differing(gj.mask, cpu_mask);
    const double gpu_ips = gj.iterations / gj.diffuse_s;
    const double inplace_ips = gi.iterations / gi.diffuse_s;
    const double cpu_ips = run.iterations / cpu_s;
    std::printf("%4d^3: seed %.1f ms | GPU jacobi %.2f it/s (%.1f Mvox/s), in place %.2f it/s | CPU x%d %.2f it/s "
                "(%.1f Mvox/s) | stroke->mask %.1f ms (readback+stats %.1f ms) | differ %zu/%zu\n"
                "        typical stroke: %zu active voxels (%.1f%%), %d iterations, stroke->mask %.1f ms "
                "(%.1f ms without settled-brick skipping; full region without: %.2f it/s); CPU twin x%d %.1f ms\n",
                n, gj.seed_ms, gpu_ips, gpu_ips * gj.active_voxels / 1e6, inplace_ips, threads, cpu_ips,
                cpu_ips * voxels / 1e6, gj.total_ms, gj.finish_ms, differ, voxels, typical.active_voxels,
                100.0 * typical.active_voxels / voxels, typical.iterations, typical.total_ms, typical_no_skip.total_ms,
                gn.iterations / gn.diffuse_s, threads, cpu_typical_ms);
    json << (first ? "\n" : ",\n") << "    {\"size\": " << n << ", \"voxels\": " << voxels
         << ", \"active_voxels\": " << gj.active_voxels << ",\n"
         << "     \"gpu_seed_pass_ms\": " << gj.seed_ms << ",\n"
         << "     \"gpu_jacobi\": {\"iterations\": " << gj.iterations << ", \"iterations_per_s\": " << gpu_ips
         << ", \"voxels_per_s\": " << gpu_ips * gj.active_voxels << "},\n"
         << "     \"gpu_jacobi_without_skipping\": {\"iterations\": " << gn.iterations << ", \"iterations_per_s\": "
         << gn.iterations / gn.diffuse_s << ", \"voxels_per_s\": " << gn.iterations / gn.diffuse_s * gn.active_voxels
         << "},\n"
         << "     \"gpu_in_place\": {\"iterations\": " << gi.iterations << ", \"iterations_per_s\": " << inplace_ips
         << ", \"voxels_per_s\": " << inplace_ips * gi.active_voxels << "},\n"
         << "     \"cpu_twin\": {\"threads\": " << threads << ", \"iterations\": " << run.iterations
         << ", \"iterations_per_s\": " << cpu_ips << ", \"voxels_per_s\": " << cpu_ips * voxels << "},\n"
         << "     \"typical_stroke\": {\"active_voxels\": " << typical.active_voxels << ", \"iterations\": "
         << typical.iterations << ", \"stroke_to_mask_ms\": " << typical.total_ms
         << ", \"stroke_to_mask_ms_without_skipping\": " << typical_no_skip.total_ms
         << ", \"cpu_twin_stroke_to_mask_ms\": " << cpu_typical_ms << ", \"cpu_twin_iterations\": "
         << cpu_typical->run.iterations << ", \"selection_differing_vs_cpu\": " << cpu_typical_differ << "},\n"
         << "     \"seed_growth_along_tube\": {\"iterations\": " << growth_iterations << ", \"seconds\": "
         << growth_skip_s << ", \"seconds_without_skipping\": " << growth_no_skip_s << "},\n"
         << "     \"stroke_to_mask_ms\": " << gj.total_ms << ", \"finish_readback_stats_ms\": " << gj.finish_ms << ",\n"
         << "     \"accuracy_vs_twin\": {\"voxels_differing\": " << differ << ", \"voxels_differing_over_1_step\": "
         << differ1 << ", \"selection_differing\": " << sel << ", \"fraction_differing\": "
         << static_cast<double>(differ) / voxels << "}}";
    first = false;
  }
  const std::string folder = std::filesystem::path(options.out).has_parent_path()
                                 ? std::filesystem::path(options.out).parent_path().string()
                                 : std::string(".");
  json << "\n  ],\n  \"streamed_selection\": " << streamed_selection_json(folder) << "\n}\n";
  std::ofstream out(options.out);
  out << json.str();
  if (!out) {
    std::fprintf(stderr, "cannot write %s\n", options.out.c_str());
    return 1;
  }
  std::printf("wrote %s\n", options.out.c_str());
  return 0;
}
