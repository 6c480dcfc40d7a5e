// Render + JPEG encode benchmark of the built-in demo (issue #2 point 11): render ms, encode ms
// and bytes per frame at 512² and 1024² (default), DVR and MIP, as JSON (stdout or --out FILE). Bounded
// for llvmpipe: few frames and a time budget per configuration; ctest runs it on a smaller demo.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "core/demo_dataset.hpp"
#include "render/default_scene.hpp"
#include "render/frame_benchmark.hpp"
#include "stream/jpeg_encoder.hpp"

using namespace fluocast;

int main(int argc, char** argv) {
  std::string out_path;
  int frames = 5;
  double seconds = 4.0;
  core::DemoOptions demo;  // full size by default
  std::vector<int> sizes{512, 1024};
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
      out_path = argv[++i];
    } else if (std::strcmp(argv[i], "--frames") == 0 && i + 1 < argc) {
      frames = std::max(1, std::atoi(argv[++i]));
    } else if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--sizes") == 0 && i + 1 < argc) {
      sizes.clear();
      const char* p = argv[++i];
      while (*p != '\0') {
        char* end = nullptr;
        const long n = std::strtol(p, &end, 10);
        if (end == p || n < 1 || n > 8192 || (*end != ',' && *end != '\0')) {
          std::cerr << "render_bench: --sizes wants a comma-separated list of sizes in 1..8192\n";
          return 2;
        }
        sizes.push_back(static_cast<int>(n));
        p = *end == ',' ? end + 1 : end;
      }
    } else if (std::strcmp(argv[i], "--demo-dims") == 0 && i + 1 < argc) {
      int x = 0, y = 0, z = 0;
      if (std::sscanf(argv[++i], "%dx%dx%d", &x, &y, &z) != 3 || x < 2 || y < 2 || z < 2 || x > 1024 || y > 1024 || z > 1024) {
        std::cerr << "render_bench: --demo-dims wants XxYxZ, each 2..1024\n";
        return 2;
      }
      demo.dims = {x, y, z};
    } else {
      std::cerr << "usage: render_bench [--out FILE] [--frames N] [--seconds S per configuration] [--demo-dims XxYxZ] [--sizes 512,1024]\n";
      return 2;
    }
  }
  auto thread = render::RenderThread::start();
  if (!thread) {
    std::cerr << "render_bench: " << thread.error().message << "\n";
    return 1;
  }
  auto dataset = core::make_demo_dataset(demo);
  auto timepoint = dataset->timepoint(0);
  if (!timepoint) {
    std::cerr << "render_bench: " << timepoint.error().message << "\n";
    return 1;
  }
  auto encoder = stream::JpegEncoder::create();
  if (!encoder) {
    std::cerr << "render_bench: " << encoder.error().message << "\n";
    return 1;
  }
  const stream::EncodeParams params;  // the interactive defaults: quality 90, 4:2:0
  render::BenchmarkOptions options;
  options.frames = frames;
  options.max_seconds = seconds;
  options.encode = [&](const render::RenderedImage& image) -> core::Result<std::size_t> {
    stream::ImageView view{image.width, image.height, image.bottom_up, image.rgba};
    auto encoded = encoder->encode(view, params);
    if (!encoded) return encoded.error();
    return encoded->jpeg->size();
  };
  std::vector<render::BenchmarkResult> results;
  for (core::RenderMode mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    for (int size : sizes) {
      core::Scene scene = render::make_default_scene(dataset->info(), 1.0);
      scene.view.mode = mode;
      core::orbit(scene.view.camera, 0.3, 0.5);  // oblique: rays cross more of the box than from the top
      options.width = size;
      options.height = size;
      auto r = render::run_frame_benchmark(*thread.value(), timepoint.value(), scene, options);
      if (!r) {
        std::cerr << "render_bench: " << r.error().message << "\n";
        return 1;
      }
      std::fprintf(stderr, "%s %dx%d: render %.1f ms (median of %d), encode %.2f ms, %.0f bytes\n", r->mode.c_str(), size,
                   size, r->render_ms_median, r->frames, r->encode_ms_median, r->bytes_per_frame_mean);
      results.push_back(r.value());
    }
  }
  const std::string json = render::benchmark_json(thread.value()->gpu_info(), dataset->info(), results);
  if (out_path.empty()) {
    std::cout << json;
  } else {
    std::ofstream file(out_path);
    file << json;
    if (!file) {
      std::cerr << "render_bench: cannot write " << out_path << "\n";
      return 1;
    }
  }
  return 0;
}
