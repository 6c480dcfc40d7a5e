#pragma once
// The render/encode benchmark shared by `fluocast bench` and tests/bench/render: N frames of one
// scene with a slowly orbiting camera (so no frame is a repeat), after warm-up frames that absorb
// texture upload and shader compilation; each frame is handed to an encoder callback. Bounded by
// a frame count and a time budget, since a software rasterizer may take seconds per frame.
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/scene.hpp"
#include "render/render_thread.hpp"

namespace fluocast::render {

// Encodes one frame and returns the payload size in bytes.
using FrameEncoder = std::function<core::Result<std::size_t>(const RenderedImage&)>;

struct BenchmarkOptions {
  int width = 512;
  int height = 512;
  int frames = 10;
  int warmup_frames = 1;
  double max_seconds = 10.0;        // stop early (after at least one timed frame) past this
  double yaw_per_frame_rad = 0.035;  // about 2 degrees
  FrameEncoder encode;               // optional
};

struct BenchmarkResult {
  int width = 0;
  int height = 0;
  std::string mode;  // "dvr" or "mip"
  double sample_distance_voxels = 0.0;
  int frames = 0;
  double render_ms_median = 0.0;  // render thread: job start to readback complete
  double render_ms_p95 = 0.0;
  double render_ms_min = 0.0;
  double frame_ms_median = 0.0;   // submit to image in hand (adds queueing and hand-off)
  double encode_ms_median = 0.0;  // 0 without an encoder
  double bytes_per_frame_mean = 0.0;
  double megasamples_per_s = 0.0;  // upper bound: rays x steps through the box, per render second
};

// Renders synchronously through `thread` (one job at a time on `key`).
core::Result<std::shared_ptr<const RenderedImage>> render_blocking(RenderThread& thread,
                                                                   std::shared_ptr<const core::Timepoint> timepoint,
                                                                   const core::Scene& scene, int width, int height,
                                                                   std::uint64_t key = 0, int raw_max_channel = -1);

core::Result<BenchmarkResult> run_frame_benchmark(RenderThread& thread, const std::shared_ptr<const core::Timepoint>& timepoint,
                                                  const core::Scene& scene, const BenchmarkOptions& options);

// {"gpu": {...}, "dataset": {...}, "results": [...]} as one JSON document.
std::string benchmark_json(const GpuInfo& gpu, const core::DatasetInfo& dataset, const std::vector<BenchmarkResult>& results);

}  // namespace fluocast::render
