#include "render/frame_benchmark.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <sstream>

#include "render/frame_setup.hpp"

namespace fluocast::render {

namespace {

using Clock = std::chrono::steady_clock;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const auto hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", std::isfinite(v) ? v : 0.0);
  return buf;
}

}  // namespace

core::Result<std::shared_ptr<const RenderedImage>> render_blocking(RenderThread& thread,
                                                                   std::shared_ptr<const core::Timepoint> timepoint,
                                                                   const core::Scene& scene, int width, int height,
                                                                   std::uint64_t key, int raw_max_channel) {
  using ImageResult = core::Result<std::shared_ptr<const RenderedImage>>;
  auto promise = std::make_shared<std::promise<ImageResult>>();
  auto future = promise->get_future();
  RenderJob job;
  job.timepoint = std::move(timepoint);
  job.scene = scene;
  job.width = width;
  job.height = height;
  job.raw_max_channel = raw_max_channel;
  job.on_done = [promise](ImageResult r) { promise->set_value(std::move(r)); };
  thread.submit(key, std::move(job));
  return future.get();
}

core::Result<BenchmarkResult> run_frame_benchmark(RenderThread& thread, const std::shared_ptr<const core::Timepoint>& timepoint,
                                                  const core::Scene& scene, const BenchmarkOptions& options) {
  if (options.frames < 1 || options.warmup_frames < 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the benchmark needs at least one frame");
  }
  auto setup = make_frame_setup(timepoint.get(), scene, options.width, options.height);
  if (!setup) return setup.error();

  BenchmarkResult result;
  result.width = options.width;
  result.height = options.height;
  result.mode = scene.view.mode == core::RenderMode::kMip ? "mip" : "dvr";
  result.sample_distance_voxels = scene.view.sample_distance_voxels;
  core::Scene s = scene;
  std::vector<double> render_ms;
  std::vector<double> frame_ms;
  std::vector<double> encode_ms;
  double bytes = 0.0;
  const auto started = Clock::now();
  for (int i = 0; i < options.warmup_frames + options.frames; ++i) {
    core::orbit(s.view.camera, options.yaw_per_frame_rad, 0.0);
    s.revision = static_cast<std::uint64_t>(i);
    const auto t0 = Clock::now();
    auto image = render_blocking(thread, timepoint, s, options.width, options.height);
    if (!image) return image.error();
    const double wall = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    double encode = 0.0;
    std::size_t size = 0;
    if (options.encode) {
      const auto e0 = Clock::now();
      auto encoded = options.encode(*image.value());
      if (!encoded) return encoded.error();
      encode = std::chrono::duration<double, std::milli>(Clock::now() - e0).count();
      size = encoded.value();
    }
    if (i < options.warmup_frames) continue;
    render_ms.push_back(image.value()->render_ms);
    frame_ms.push_back(wall);
    encode_ms.push_back(encode);
    bytes += static_cast<double>(size);
    const double elapsed = std::chrono::duration<double>(Clock::now() - started).count();
    if (elapsed > options.max_seconds) break;
  }
  result.frames = static_cast<int>(render_ms.size());
  result.render_ms_median = percentile(render_ms, 0.5);
  result.render_ms_p95 = percentile(render_ms, 0.95);
  result.render_ms_min = *std::min_element(render_ms.begin(), render_ms.end());
  result.frame_ms_median = percentile(frame_ms, 0.5);
  result.encode_ms_median = percentile(encode_ms, 0.5);
  result.bytes_per_frame_mean = bytes / result.frames;
  // Samples if every ray crossed the whole box diagonal: a rough, comparable throughput figure.
  const double diagonal_steps = static_cast<double>(setup->max_steps);
  const double samples = static_cast<double>(options.width) * options.height * diagonal_steps *
                         std::max<std::size_t>(1, setup->cast_channels.size());
  result.megasamples_per_s = result.render_ms_median > 0.0 ? samples / (result.render_ms_median * 1e3) : 0.0;
  return result;
}

std::string benchmark_json(const GpuInfo& gpu, const core::DatasetInfo& dataset, const std::vector<BenchmarkResult>& results) {
  std::ostringstream out;
  out << "{\n  \"gpu\": {\"platform\": " << json_string(gpu.platform) << ", \"vendor\": " << json_string(gpu.vendor)
      << ", \"renderer\": " << json_string(gpu.renderer) << ", \"version\": " << json_string(gpu.version) << "},\n";
  out << "  \"dataset\": {\"name\": " << json_string(dataset.name) << ", \"dims\": [" << dataset.dims.x << ", "
      << dataset.dims.y << ", " << dataset.dims.z << "], \"channels\": " << dataset.channel_count
      << ", \"voxel_size_um\": [" << number(dataset.voxel_size_um.x) << ", " << number(dataset.voxel_size_um.y) << ", "
      << number(dataset.voxel_size_um.z) << "]},\n  \"results\": [";
  for (std::size_t i = 0; i < results.size(); ++i) {
    const BenchmarkResult& r = results[i];
    out << (i == 0 ? "\n" : ",\n") << "    {\"width\": " << r.width << ", \"height\": " << r.height
        << ", \"mode\": " << json_string(r.mode) << ", \"sample_distance_voxels\": " << number(r.sample_distance_voxels)
        << ", \"frames\": " << r.frames << ", \"render_ms_median\": " << number(r.render_ms_median)
        << ", \"render_ms_p95\": " << number(r.render_ms_p95) << ", \"render_ms_min\": " << number(r.render_ms_min)
        << ", \"frame_ms_median\": " << number(r.frame_ms_median) << ", \"encode_ms_median\": " << number(r.encode_ms_median)
        << ", \"bytes_per_frame\": " << number(r.bytes_per_frame_mean)
        << ", \"megasamples_per_s\": " << number(r.megasamples_per_s) << "}";
  }
  out << "\n  ]\n}\n";
  return out.str();
}

}  // namespace fluocast::render
