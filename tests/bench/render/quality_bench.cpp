// Speed against error (issue #4 point 12, first part), as JSON (stdout or --out FILE):
//  - sample distance 0.25..4 voxels: render ms and PSNR against a reference at 1/16 voxel
//    (1/8 of the default 0.5-voxel step), DVR and MIP;
//  - JPEG quality 30..100 at 4:2:0 and 4:4:4: bytes, encode ms, PSNR of the decoded frame;
//  - empty-space skipping on a thresholded scene: ms with and without, and whether the images match.
// Bounded for llvmpipe by --size and --demo-dims (ctest runs it small).
#include <turbojpeg.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "core/demo_dataset.hpp"
#include "reference/render/reference_raycaster.hpp"
#include "render/default_scene.hpp"
#include "render/frame_benchmark.hpp"
#include "stream/jpeg_encoder.hpp"

using namespace fluocast;

namespace {

using Image = std::shared_ptr<const render::RenderedImage>;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", std::isfinite(v) ? v : 999.0);  // 999 dB = identical
  return buf;
}

// Median render ms of `frames` renders of `scene`, alternating two keys so no frame is a reuse.
core::Result<double> time_scene(render::RenderThread& thread, const std::shared_ptr<const core::Timepoint>& tp,
                                core::Scene scene, int size, int frames, Image* last) {
  std::vector<double> ms;
  for (int i = 0; i < frames + 1; ++i) {
    scene.revision = static_cast<std::uint64_t>(i);
    auto image = render::render_blocking(thread, tp, scene, size, size, static_cast<std::uint64_t>(100 + i % 2));
    if (!image) return image.error();
    if (i > 0) ms.push_back(image.value()->render_ms);  // the first absorbs upload and compile
    if (last) *last = image.value();
  }
  return median(ms);
}

core::Result<std::vector<std::uint8_t>> decode(const std::string& jpeg, int width, int height) {
  tjhandle h = tjInitDecompress();
  if (h == nullptr) return core::make_error(core::ErrorCode::kInternal, "tjInitDecompress failed");
  std::vector<std::uint8_t> rgba(static_cast<std::size_t>(width) * height * 4);
  // Flip back to bottom-up like the rendered image (the encoder wrote it top-down).
  const int rc = tjDecompress2(h, reinterpret_cast<const unsigned char*>(jpeg.data()), jpeg.size(), rgba.data(), width,
                               width * 4, height, TJPF_RGBA, TJFLAG_BOTTOMUP);
  tjDestroy(h);
  if (rc != 0) return core::make_error(core::ErrorCode::kCorruptData, "JPEG decode failed");
  return rgba;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path;
  int size = 256;
  int frames = 3;
  core::DemoOptions demo;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
      out_path = argv[++i];
    } else if (std::strcmp(argv[i], "--size") == 0 && i + 1 < argc) {
      size = std::clamp(std::atoi(argv[++i]), 8, 4096);
    } else if (std::strcmp(argv[i], "--frames") == 0 && i + 1 < argc) {
      frames = std::clamp(std::atoi(argv[++i]), 1, 1000);
    } else if (std::strcmp(argv[i], "--demo-dims") == 0 && i + 1 < argc) {
      int x = 0, y = 0, z = 0;
      if (std::sscanf(argv[++i], "%dx%dx%d", &x, &y, &z) != 3 || std::min({x, y, z}) < 2 || std::max({x, y, z}) > 1024) {
        std::cerr << "quality_bench: --demo-dims wants XxYxZ, each 2..1024\n";
        return 2;
      }
      demo.dims = {x, y, z};
    } else {
      std::cerr << "usage: quality_bench [--out FILE] [--size N] [--frames N] [--demo-dims XxYxZ]\n";
      return 2;
    }
  }
  auto fail = [](const core::Error& e) {
    std::cerr << "quality_bench: " << e.message << "\n";
    return 1;
  };
  auto thread = render::RenderThread::start();
  if (!thread) return fail(thread.error());
  render::RenderThreadOptions no_skip_options;
  no_skip_options.skip_empty_space = false;
  auto no_skip = render::RenderThread::start(no_skip_options);
  if (!no_skip) return fail(no_skip.error());
  auto dataset = core::make_demo_dataset(demo);
  auto tp_result = dataset->timepoint(0);
  if (!tp_result) return fail(tp_result.error());
  const auto tp = tp_result.value();

  std::ostringstream json;
  json << "{\n  \"gpu\": {\"renderer\": \"" << thread.value()->gpu_info().renderer << "\"},\n  \"dataset\": {\"dims\": ["
       << demo.dims.x << ", " << demo.dims.y << ", " << demo.dims.z << "]},\n  \"size\": " << size << ",\n";

  // 1. Sample distance against error.
  json << "  \"sample_distance\": [";
  bool first = true;
  for (core::RenderMode mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    core::Scene scene = render::make_default_scene(dataset->info(), 1.0);
    scene.view.mode = mode;
    core::orbit(scene.view.camera, 0.3, 0.5);
    scene.view.sample_distance_voxels = 0.0625f;
    Image reference;
    if (auto r = time_scene(*thread.value(), tp, scene, size, 1, &reference); !r) return fail(r.error());
    for (float d : {0.25f, 0.5f, 1.0f, 2.0f, 4.0f}) {
      scene.view.sample_distance_voxels = d;
      Image image;
      auto ms = time_scene(*thread.value(), tp, scene, size, frames, &image);
      if (!ms) return fail(ms.error());
      const auto diff = reference::compare_rgba8(image->rgba, reference->rgba);
      json << (first ? "\n" : ",\n") << "    {\"mode\": \"" << (mode == core::RenderMode::kMip ? "mip" : "dvr")
           << "\", \"sample_distance_voxels\": " << num(d) << ", \"render_ms\": " << num(ms.value())
           << ", \"psnr_db\": " << num(diff.psnr_db) << ", \"max_abs\": " << num(diff.max_abs) << "}";
      std::fprintf(stderr, "%s step %.2f: %.1f ms, PSNR %.1f dB\n", mode == core::RenderMode::kMip ? "mip" : "dvr", d,
                   ms.value(), diff.psnr_db);
      first = false;
    }
  }
  json << "\n  ],\n";

  // 2. JPEG quality against bytes and error, on the default DVR frame.
  core::Scene scene = render::make_default_scene(dataset->info(), 1.0);
  core::orbit(scene.view.camera, 0.3, 0.5);
  Image frame;
  if (auto r = time_scene(*thread.value(), tp, scene, size, 1, &frame); !r) return fail(r.error());
  auto encoder = stream::JpegEncoder::create();
  if (!encoder) return fail(encoder.error());
  json << "  \"jpeg\": [";
  first = true;
  for (auto sub : {stream::Subsampling::k420, stream::Subsampling::k444}) {
    for (int q : {30, 50, 70, 80, 90, 95, 100}) {
      std::vector<double> ms;
      std::size_t bytes = 0;
      std::string last;
      for (int i = 0; i < 5; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        auto encoded = encoder->encode({frame->width, frame->height, frame->bottom_up, frame->rgba}, {q, sub});
        if (!encoded) return fail(encoded.error());
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        bytes = encoded->jpeg->size();
        last = *encoded->jpeg;
      }
      auto decoded = decode(last, frame->width, frame->height);
      if (!decoded) return fail(decoded.error());
      const auto diff = reference::compare_rgba8(decoded.value(), frame->rgba);
      json << (first ? "\n" : ",\n") << "    {\"subsampling\": \"" << (sub == stream::Subsampling::k420 ? "4:2:0" : "4:4:4")
           << "\", \"quality\": " << q << ", \"bytes\": " << bytes << ", \"encode_ms\": " << num(median(ms))
           << ", \"psnr_db\": " << num(diff.psnr_db) << "}";
      first = false;
    }
  }
  json << "\n  ],\n";

  // 3. Empty-space skipping on a thresholded scene.
  core::Scene thresholded = render::make_default_scene(dataset->info(), 1.0);
  core::orbit(thresholded.view.camera, 0.3, 0.5);
  for (auto& ch : thresholded.channels) ch.low_threshold = 0.3f;
  json << "  \"empty_space_skipping\": [";
  first = true;
  for (core::RenderMode mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    thresholded.view.mode = mode;
    Image with;
    Image without;
    auto ms_with = time_scene(*thread.value(), tp, thresholded, size, frames, &with);
    auto ms_without = time_scene(*no_skip.value(), tp, thresholded, size, frames, &without);
    if (!ms_with) return fail(ms_with.error());
    if (!ms_without) return fail(ms_without.error());
    json << (first ? "\n" : ",\n") << "    {\"mode\": \"" << (mode == core::RenderMode::kMip ? "mip" : "dvr")
         << "\", \"low_threshold\": 0.3, \"ms_with_skipping\": " << num(ms_with.value())
         << ", \"ms_without\": " << num(ms_without.value()) << ", \"speedup\": " << num(ms_without.value() / ms_with.value())
         << ", \"identical\": " << (with->rgba == without->rgba ? "true" : "false") << "}";
    std::fprintf(stderr, "%s skipping: %.1f ms vs %.1f ms without\n", mode == core::RenderMode::kMip ? "mip" : "dvr",
                 ms_with.value(), ms_without.value());
    first = false;
  }
  json << "\n  ]\n}\n";

  if (out_path.empty()) {
    std::cout << json.str();
    return 0;
  }
  std::ofstream file(out_path);
  file << json.str();
  return file ? 0 : fail(core::make_error(core::ErrorCode::kIo, "cannot write " + out_path));
}
