// label_bench [--sizes WxHxD,...] [--iterations N] [--thesis] [--no-cpu] [--only-colorization] [--out file.json]
// Times Synthetic Brainbow (thesis Fig. 5.7 passes: σ 0.5 then σ 1.0 with size 100, each pass cut to
// N iterations) on the demo dataset's blob channel at each size, on the GL job and the CPU engine;
// --thesis adds the thesis' 512×512×85 × 2 × 200 iterations (2.81 s on a 2012 Radeon HD 7970).
// Also: accuracy on 16 touching cells, GPU connected components vs CPU union-find, tracking.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "core/demo_dataset.hpp"
#include "gpu/egl_context.hpp"
#include "label/brainbow.hpp"
#include "label/components.hpp"
#include "label/gpu_label_job.hpp"
#include "label/label_textures.hpp"
#include "label/live_run.hpp"
#include "label/sparse_components.hpp"
#include "segment/sparse_mask.hpp"
#include "label/tracking.hpp"
#include "reference_label.hpp"
#include "synthetic_cells.hpp"

using namespace fluocast;
using namespace fluocast::label;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string dims_text(glm::ivec3 d) { return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z); }

bool parse_dims(const std::string& s, glm::ivec3& d) { return std::sscanf(s.c_str(), "%dx%dx%d", &d.x, &d.y, &d.z) == 3; }

std::shared_ptr<const core::Volume> demo_blobs(glm::ivec3 dims) {
  core::DemoOptions o;
  o.dims = dims;
  auto ds = core::make_demo_dataset(o);
  return ds->timepoint(0).value()->channels[1];
}

BrainbowParams thesis_params(int iterations_per_pass) {
  BrainbowParams p;
  p.seed = 1;
  p.passes = thesis_brainbow_passes();
  for (auto& pass : p.passes) pass.iterations = iterations_per_pass;
  return p;
}

// Runs a GL job to the end in slices of 50 iterations; returns seconds (GPU work finished).
double time_gpu(gpu::ShaderLibrary& shaders, const core::Volume& v, const BrainbowParams& p, LabelVolume* out) {
  const auto t0 = Clock::now();
  auto job = GpuLabelJob::create_brainbow(shaders, v, p);
  if (!job) {
    std::fprintf(stderr, "GPU job: %s\n", job.error().message.c_str());
    return -1.0;
  }
  JobProgress progress;
  do {
    auto r = job->step(50);
    if (!r) {
      std::fprintf(stderr, "GPU step: %s\n", r.error().message.c_str());
      return -1.0;
    }
    progress = *r;
  } while (!progress.finished);
  glFinish();  // benchmark only: the render thread never waits like this
  const double s = seconds_since(t0);
  if (out != nullptr) *out = job->read_labels().value();
  return s;
}

std::string match_json(const reference::TruthMatch& m) {
  char b[256];
  std::snprintf(b, sizeof b, "{\"labels\": %zu, \"truth\": %zu, \"mean_iou\": %.4f, \"min_iou\": %.4f, \"cells_iou_ge_0.8\": %zu}",
                m.label_count, m.truth_count, m.mean_iou, m.min_iou, m.cells_above_08);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<glm::ivec3> sizes = {{64, 64, 16}, {128, 128, 32}, {256, 256, 32}};
  int iterations = 40;
  bool thesis = false;
  bool cpu = true;
  bool only_colorization = false;  // skip accuracy, components and tracking (large sizes)
  std::string out_path = "label_bench.json";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--sizes" && i + 1 < argc) {
      sizes.clear();
      std::stringstream ss(argv[++i]);
      std::string item;
      while (std::getline(ss, item, ',')) {
        glm::ivec3 d;
        if (!parse_dims(item, d) || d.x <= 0 || d.y <= 0 || d.z <= 0) {
          std::fprintf(stderr, "bad size '%s' (want WxHxD)\n", item.c_str());
          return 2;
        }
        sizes.push_back(d);
      }
    } else if (a == "--iterations" && i + 1 < argc) {
      iterations = std::atoi(argv[++i]);
      if (iterations <= 0) {
        std::fprintf(stderr, "--iterations must be positive\n");
        return 2;
      }
    } else if (a == "--thesis") {
      thesis = true;
    } else if (a == "--no-cpu") {
      cpu = false;
    } else if (a == "--only-colorization") {
      only_colorization = true;
    } else if (a == "--out" && i + 1 < argc) {
      out_path = argv[++i];
    } else {
      std::fprintf(stderr, "usage: label_bench [--sizes WxHxD,...] [--iterations N] [--thesis] [--no-cpu] [--only-colorization] [--out f]\n");
      return 2;
    }
  }
  auto ctx = gpu::EglContext::create();
  if (!ctx) {
    std::fprintf(stderr, "no GL context: %s\n", ctx.error().message.c_str());
    return 1;
  }
  gpu::ShaderLibrary shaders;
  std::ostringstream json;
  json << "{\n  \"device\": {\"renderer\": \"" << (*ctx)->info().renderer << "\", \"platform\": \""
       << (*ctx)->info().platform << "\"},\n";

  // Warm-up: compile every program variant once so timings exclude shader compilation.
  {
    auto v = demo_blobs({16, 16, 8});
    BrainbowParams p = thesis_params(2);
    MergePass cell = p.passes[0];
    cell.measure.kind = MeasureKind::kCell;
    p.passes.push_back(cell);
    time_gpu(shaders, *v, p, nullptr);
    LabelVolume m({8, 8, 2}, {1, 1, 1});
    (void)gpu_connected_components(shaders, m);
  }

  // 1. Colorization speed against size.
  json << "  \"colorization\": {\"passes\": \"thesis Fig. 5.7: sigma 0.5, then sigma 1.0 with size 100\", "
          "\"data\": \"demo dataset blob channel (16-bit, 12 significant bits)\", \"runs\": [\n";
  double best_gpu_rate = 0.0;
  for (std::size_t k = 0; k < sizes.size(); ++k) {
    const glm::ivec3 d = sizes[k];
    auto v = demo_blobs(d);
    const BrainbowParams p = thesis_params(iterations);
    const double voxel_iterations = double(LabelVolume::voxel_count_of(d)) * 2.0 * iterations;
    const double gpu_s = time_gpu(shaders, *v, p, nullptr);
    double cpu_s = -1.0;
    if (cpu) {
      const auto t0 = Clock::now();
      auto r = run_brainbow_cpu(*v, p);
      cpu_s = r ? seconds_since(t0) : -1.0;
    }
    if (gpu_s > 0) best_gpu_rate = std::max(best_gpu_rate, voxel_iterations / gpu_s);
    char line[512];
    std::snprintf(line, sizeof line,
                  "    {\"dims\": \"%s\", \"iterations\": %d, \"gpu_s\": %.4f, \"cpu_s\": %.4f, "
                  "\"gpu_voxel_iterations_per_s\": %.4g, \"cpu_voxel_iterations_per_s\": %.4g}%s\n",
                  dims_text(d).c_str(), 2 * iterations, gpu_s, cpu_s, gpu_s > 0 ? voxel_iterations / gpu_s : 0.0,
                  cpu_s > 0 ? voxel_iterations / cpu_s : 0.0, k + 1 < sizes.size() ? "," : "");
    json << line;
    std::printf("%s", line);
  }
  const double thesis_voxel_iterations = 512.0 * 512.0 * 85.0 * 400.0;
  json << "  ]},\n  \"thesis_512x512x85_400_iterations\": {\"reference_s\": 2.81, \"reference_device\": \"AMD Radeon HD 7970 (2012)\", "
       << "\"extrapolated_gpu_s\": " << (best_gpu_rate > 0 ? thesis_voxel_iterations / best_gpu_rate : -1.0);
  if (thesis) {
    auto v = demo_blobs({512, 512, 85});
    const double s = time_gpu(shaders, *v, thesis_params(200), nullptr);
    json << ", \"measured_gpu_s\": " << s;
    std::printf("thesis size on GPU: %.3f s\n", s);
  }
  if (only_colorization) {
    json << "}\n}\n";
    std::ofstream out(out_path);
    out << json.str();
    std::printf("%s", json.str().c_str());
    return out ? 0 : 1;
  }
  json << "},\n";

  // 2. Accuracy on touching cells (CPU engine and GPU job, same seed).
  {
    auto scene = reference::make_touching_cells({48, 48, 16}, 4, 4, 1, 3);
    scene.noise_amplitude = 0.04;
    const auto cells = reference::render_cells(scene);
    BrainbowParams p;
    p.seed = 3;
    p.passes = reference::cell_scene_passes();
    LabelVolume gpu_labels;
    const double gpu_s = time_gpu(shaders, cells.volume, p, &gpu_labels);
    const auto t0 = Clock::now();
    const auto cpu_labels = run_brainbow_cpu(cells.volume, p).value();
    const double cpu_s = seconds_since(t0);
    std::size_t same = 0;
    for (std::size_t i = 0; i < cpu_labels.ids.size(); ++i) same += cpu_labels.ids[i] == gpu_labels.ids[i];
    json << "  \"accuracy\": {\"scene\": \"16 touching cells, 48x48x16, noise 0.04, cell measure 60 + 100 iterations\", "
         << "\"cpu\": " << match_json(reference::match_to_truth(cpu_labels, cells.truth))
         << ", \"gpu\": " << match_json(reference::match_to_truth(gpu_labels, cells.truth))
         << ", \"gpu_cpu_voxel_agreement\": " << double(same) / cpu_labels.ids.size() << ", \"gpu_s\": " << gpu_s
         << ", \"cpu_s\": " << cpu_s << "},\n";
  }

  // 3. Connected components: GPU ID propagation (shuffled IDs) vs CPU union-find.
  json << "  \"components\": [\n";
  for (std::size_t k = 0; k < sizes.size(); ++k) {
    const glm::ivec3 d = sizes[k];
    auto v = demo_blobs(d);
    const LabelVolume mask = threshold_mask(*v, 0.25f).value();
    auto t0 = Clock::now();
    int gpu_iterations = 0;
    auto gpu_cc = gpu_connected_components(shaders, mask, &gpu_iterations);
    const double gpu_s = seconds_since(t0);
    t0 = Clock::now();
    const auto lib_cc = connected_components(mask, Connectivity::k26).value();
    const double lib_s = seconds_since(t0);
    t0 = Clock::now();
    const auto plain = reference::union_find_components(mask);
    const double plain_s = seconds_since(t0);
    std::size_t fg = 0;
    for (auto id : mask.ids) fg += id != 0;
    const std::size_t count = analyze_components(lib_cc)->count();
    // Issue #9 p5: the same analysis brick by brick over a sparse mask (a streamed channel's
    // selection), with statistics, against the whole-volume engine with statistics.
    t0 = Clock::now();
    const auto whole_table = analyze_components(connected_components(mask, Connectivity::k26).value(), v.get()).value();
    const double whole_stats_s = seconds_since(t0);
    core::Volume mask_u8(d, core::DataType::kU8, v->spacing_um());
    for (std::size_t i = 0; i < mask.ids.size(); ++i) mask_u8.as<std::uint8_t>()[i] = mask.ids[i] != 0 ? 255 : 0;
    const auto sparse = segment::sparse_from_dense(mask_u8, *v).value();
    t0 = Clock::now();
    auto brickwise = sparse_mask_components(*sparse, v.get());
    const double sparse_s = seconds_since(t0);
    const bool sparse_same = brickwise && brickwise->table.count() == whole_table.count() &&
                             brickwise->table.foreground_voxels == whole_table.foreground_voxels;
    char line[768];
    std::snprintf(line, sizeof line,
                  "    {\"dims\": \"%s\", \"foreground_voxels\": %zu, \"components\": %zu, \"gpu_s\": %.4f, "
                  "\"gpu_iterations\": %d, \"cpu_union_find_s\": %.4f, \"cpu_plain_union_find_s\": %.4f, \"identical\": %s, "
                  "\"cpu_with_stats_s\": %.4f, \"sparse_brickwise_with_stats_s\": %.4f, \"sparse_bricks\": %zu, "
                  "\"sparse_peak_bytes\": %zu, \"sparse_identical\": %s}%s\n",
                  dims_text(d).c_str(), fg, count, gpu_cc ? gpu_s : -1.0, gpu_iterations, lib_s, plain_s,
                  gpu_cc && gpu_cc->ids == lib_cc.ids && plain.ids == lib_cc.ids ? "true" : "false", whole_stats_s,
                  brickwise ? sparse_s : -1.0, sparse->allocated_bricks(), brickwise ? brickwise->peak_bytes : 0,
                  sparse_same ? "true" : "false", k + 1 < sizes.size() ? "," : "");
    json << line;
    std::printf("%s", line);
  }
  json << "  ],\n";

  // 4. Tracking: Brainbow per timepoint (CPU), then matching; link recovery against truth.
  {
    auto scene = reference::make_touching_cells({48, 48, 16}, 4, 4, 1, 21);
    scene.noise_amplitude = 0.03;
    const int timepoints = 4;
    std::vector<reference::Rendered> frames;
    std::vector<LabelVolume> labels;
    BrainbowParams p;
    p.passes = reference::cell_scene_passes();
    for (int t = 0; t < timepoints; ++t) {
      scene.seed = 100 + t;
      frames.push_back(reference::render_cells(scene));
      p.seed = 1000 + t;
      LabelVolume l;
      time_gpu(shaders, frames.back().volume, p, &l);
      labels.push_back(std::move(l));
      scene = reference::moved(scene, 1.5, 7 + t);
    }
    const auto t0 = Clock::now();
    const auto r = track_labels(labels).value();
    const double track_s = seconds_since(t0);
    const auto [links, recovered] = reference::link_recovery(frames, r.labels, static_cast<std::uint32_t>(scene.cells.size()));
    json << "  \"tracking\": {\"timepoints\": " << timepoints << ", \"cells\": " << scene.cells.size()
         << ", \"true_links\": " << links << ", \"recovered_links\": " << recovered << ", \"tracks\": " << r.tracks.size()
         << ", \"matching_optimal\": " << (r.optimal ? "true" : "false") << ", \"track_s\": " << track_s << "},\n";
    std::printf("tracking: %d of %d links\n", recovered, links);
  }
  // 5. The live service's path (issue #8): LiveLabelRun in 12 ms GPU slices between frames, the
  // CPU analysis at the end (compact IDs, components, colours) and the label texture upload.
  {
    auto scene = reference::make_touching_cells({64, 64, 16}, 4, 4, 1, 5);
    scene.noise_amplitude = 0.03;
    auto volume = std::make_shared<const core::Volume>(reference::render_cells(scene).volume);
    BrainbowParams p;
    p.passes = tracking_passes();
    const auto t0 = Clock::now();
    auto run = LiveLabelRun::brainbow(shaders, volume, 0, p).value();
    int slices = 0;
    double worst_slice_ms = 0.0;
    while (true) {
      const auto s0 = Clock::now();
      auto progress = run.step(12.0).value();
      worst_slice_ms = std::max(worst_slice_ms, seconds_since(s0) * 1000.0);
      ++slices;
      if (progress.finished) break;
    }
    const double slices_s = seconds_since(t0);
    const auto a0 = Clock::now();
    auto result = run.finish().value();
    const double analysis_s = seconds_since(a0);
    const auto u0 = Clock::now();
    auto textures = LabelTextures::upload(result.labels[0], result.lookup).value();
    glFinish();
    const double upload_ms = seconds_since(u0) * 1000.0;
    json << "  \"live\": {\"dims\": \"64x64x16\", \"passes\": \"tracking preset\", \"slice_budget_ms\": 12, \"slices\": "
         << slices << ", \"worst_slice_ms\": " << worst_slice_ms << ", \"labeling_s\": " << slices_s
         << ", \"analysis_s\": " << analysis_s << ", \"texture_upload_ms\": " << upload_ms
         << ", \"components\": " << result.components[0].count() << "}\n}\n";
    std::printf("live: %d slices (worst %.1f ms), %.2f s labelling, %.3f s analysis, %.1f ms upload, %zu components\n",
                slices, worst_slice_ms, slices_s, analysis_s, upload_ms, result.components[0].count());
  }
  std::ofstream out(out_path);
  out << json.str();
  if (!out) {
    std::fprintf(stderr, "cannot write %s\n", out_path.c_str());
    return 1;
  }
  std::printf("%s", json.str().c_str());
  return 0;
}
