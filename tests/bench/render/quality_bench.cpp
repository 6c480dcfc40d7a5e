// Speed against error (issue #4 point 12, first part), as JSON (stdout or --out FILE):
//  - sample distance 0.25..4 voxels: render ms and PSNR against a reference at 1/16 voxel
//    (1/8 of the default 0.5-voxel step), DVR and MIP;
//  - JPEG quality 30..100 at 4:2:0 and 4:4:4: bytes, encode ms, PSNR of the decoded frame;
//  - empty-space skipping on a thresholded scene: ms with and without, and whether the images match;
//  - interactive resolution scales 0.25..1: render ms and PSNR of the frame upscaled (bilinear, as
//    the browser stretches it) against the same 1/16-voxel reference, DVR and MIP;
//  - skips: a 2D-only update (view tone) and a one-channel change in composite mode against a
//    full frame (camera turn); a colormap change of a colour-mapped MIP against its camera turn.
// tests/bench/plot_bench.py turns the JSON into plots (or a text table without matplotlib).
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

// Median render ms of `frames` renders of `scene`, each under a new key so no frame reuses a
// previous frame or cached layer images (a full cast every time).
core::Result<double> time_scene(render::RenderThread& thread, const std::shared_ptr<const core::Timepoint>& tp,
                                core::Scene scene, int size, int frames, Image* last, int height = 0) {
  static std::uint64_t next_key = 100;
  std::vector<double> ms;
  for (int i = 0; i < frames + 1; ++i) {
    scene.revision = static_cast<std::uint64_t>(i);
    auto image = render::render_blocking(thread, tp, scene, size, height > 0 ? height : size, next_key++);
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

// Bilinear upscale of a bottom-up RGBA8 image to width x height (pixel centres aligned, clamp to
// edge), as a browser stretches a smaller interactive frame.
std::vector<std::uint8_t> upscale(const render::RenderedImage& img, int width, int height) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(width) * height * 4);
  for (int y = 0; y < height; ++y) {
    const double v = std::clamp((y + 0.5) * img.height / height - 0.5, 0.0, img.height - 1.0);
    const int y0 = static_cast<int>(v);
    const int y1 = std::min(y0 + 1, img.height - 1);
    const double b = v - y0;
    for (int x = 0; x < width; ++x) {
      const double u = std::clamp((x + 0.5) * img.width / width - 0.5, 0.0, img.width - 1.0);
      const int x0 = static_cast<int>(u);
      const int x1 = std::min(x0 + 1, img.width - 1);
      const double a = u - x0;
      for (int c = 0; c < 4; ++c) {
        auto at = [&](int xx, int yy) { return img.rgba[(static_cast<std::size_t>(yy) * img.width + xx) * 4 + c]; };
        const double value = (1 - a) * (1 - b) * at(x0, y0) + a * (1 - b) * at(x1, y0) + (1 - a) * b * at(x0, y1) + a * b * at(x1, y1);
        out[(static_cast<std::size_t>(y) * width + x) * 4 + c] = static_cast<std::uint8_t>(std::lround(value));
      }
    }
  }
  return out;
}

// Median ms of `frames` updates on one key, each first rendering `base` then `changed(i)`; only the
// second render of each pair is timed.
template <typename Change>
core::Result<double> time_update(render::RenderThread& thread, const std::shared_ptr<const core::Timepoint>& tp,
                                 core::Scene base, Change changed, int size, int frames, std::uint64_t key) {
  std::vector<double> ms;
  std::uint64_t revision = 1;
  for (int i = 0; i < frames + 1; ++i) {
    base.revision = revision++;
    if (auto r = render::render_blocking(thread, tp, base, size, size, key); !r) return r.error();
    core::Scene next = changed(base, i);
    next.revision = revision++;
    auto image = render::render_blocking(thread, tp, next, size, size, key);
    if (!image) return image.error();
    if (i > 0) ms.push_back(image.value()->render_ms);
  }
  return median(ms);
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
  json << "\n  ],\n";

  // 4. Interactive resolution scales against error (same reference as 1.).
  json << "  \"resolution_scale\": [";
  first = true;
  for (core::RenderMode mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    core::Scene s = render::make_default_scene(dataset->info(), 1.0);
    s.view.mode = mode;
    core::orbit(s.view.camera, 0.3, 0.5);
    s.view.sample_distance_voxels = 0.0625f;
    Image reference;
    if (auto r = time_scene(*thread.value(), tp, s, size, 1, &reference); !r) return fail(r.error());
    s.view.sample_distance_voxels = 0.5f;
    for (double scale : {0.25, 0.375, 0.5, 0.75, 1.0}) {
      const int scaled = std::max(1, static_cast<int>(std::lround(size * scale)));
      Image image;
      auto ms = time_scene(*thread.value(), tp, s, scaled, frames, &image);
      if (!ms) return fail(ms.error());
      const auto diff = reference::compare_rgba8(upscale(*image, size, size), reference->rgba);
      json << (first ? "\n" : ",\n") << "    {\"mode\": \"" << (mode == core::RenderMode::kMip ? "mip" : "dvr")
           << "\", \"scale\": " << num(scale) << ", \"pixels\": " << scaled << ", \"render_ms\": " << num(ms.value())
           << ", \"psnr_db\": " << num(diff.psnr_db) << "}";
      std::fprintf(stderr, "%s scale %.3f (%d px): %.1f ms, PSNR %.1f dB\n", mode == core::RenderMode::kMip ? "mip" : "dvr",
                   scale, scaled, ms.value(), diff.psnr_db);
      first = false;
    }
  }
  json << "\n  ],\n";

  // 5. Skips: 2D-only update and one re-cast layer against a full frame.
  core::Scene base = render::make_default_scene(dataset->info(), 1.0);
  core::orbit(base.view.camera, 0.3, 0.5);
  base.view.channel_mix = core::ChannelMix::kComposite;
  auto full = time_update(*thread.value(), tp, base, [](core::Scene s, int i) {
    core::orbit(s.view.camera, 0.01 * (i + 1), 0.0);
    return s;
  }, size, frames, 90001);
  auto tone_only = time_update(*thread.value(), tp, base, [](core::Scene s, int i) {
    s.view.tone.gamma = 1.2f + 0.1f * static_cast<float>(i);
    return s;
  }, size, frames, 90002);
  auto one_layer = time_update(*thread.value(), tp, base, [](core::Scene s, int i) {
    s.channels[1].low_threshold = 0.05f + 0.01f * static_cast<float>(i);
    return s;
  }, size, frames, 90003);
  // Colour-mapped MIP: a camera turn against a colormap change (2D-only: the layer keeps the MIP value).
  core::Scene mapped = base;
  mapped.view.mode = core::RenderMode::kMip;
  mapped.view.colormap = core::Colormap::kHot;
  auto mip_full = time_update(*thread.value(), tp, mapped, [](core::Scene s, int i) {
    core::orbit(s.view.camera, 0.01 * (i + 1), 0.0);
    return s;
  }, size, frames, 90004);
  auto colormap_only = time_update(*thread.value(), tp, mapped, [](core::Scene s, int i) {
    s.view.colormap = i % 2 == 0 ? core::Colormap::kRainbow : core::Colormap::kCool;
    return s;
  }, size, frames, 90005);
  if (!full) return fail(full.error());
  if (!tone_only) return fail(tone_only.error());
  if (!one_layer) return fail(one_layer.error());
  if (!mip_full) return fail(mip_full.error());
  if (!colormap_only) return fail(colormap_only.error());
  json << "  \"skips\": {\"mode\": \"dvr composite, 3 channels\", \"full_frame_ms\": " << num(full.value())
       << ", \"two_d_only_ms\": " << num(tone_only.value()) << ", \"one_layer_recast_ms\": " << num(one_layer.value())
       << ", \"two_d_speedup\": " << num(full.value() / tone_only.value())
       << ", \"one_layer_speedup\": " << num(full.value() / one_layer.value())
       << ", \"colormap_mip_full_frame_ms\": " << num(mip_full.value())
       << ", \"colormap_change_ms\": " << num(colormap_only.value())
       << ", \"colormap_change_speedup\": " << num(mip_full.value() / colormap_only.value()) << "},\n";
  std::fprintf(stderr, "skips: full %.1f ms, 2D-only %.1f ms, one layer %.1f ms; colour-mapped MIP full %.1f ms, "
               "colormap change %.1f ms\n", full.value(), tone_only.value(), one_layer.value(), mip_full.value(),
               colormap_only.value());

  // 6. Several views (SPEC §3) in one size x size frame: full casts of each layout, and a quad
  // where one view's camera moves (only that view re-casts, the others reuse their layers).
  const glm::dvec3 extent = render::dataset_extent_um(dataset->info());
  auto layout_scene = [&](core::ViewLayout layout) {
    core::Scene s = base;
    s.view.channel_mix = core::ChannelMix::kDepth;
    s.layout = layout;
    const core::StandardView directions[3] = {core::StandardView::kFront, core::StandardView::kRight,
                                              core::StandardView::kBottom};
    for (int v = 1; v < core::view_count(layout); ++v) {
      core::ViewParams view = s.view;
      const auto tile = core::view_tile(layout, v, size, size);
      view.camera = core::standard_camera(directions[v - 1], extent, static_cast<double>(tile.width) / tile.height,
                                          s.view.camera.projection);
      s.extra_views.push_back(view);
    }
    return s;
  };
  json << "  \"views\": [";
  first = true;
  for (auto layout : {core::ViewLayout::kSingle, core::ViewLayout::kSideBySide, core::ViewLayout::kQuad}) {
    auto ms = time_scene(*thread.value(), tp, layout_scene(layout), size, frames, nullptr);
    if (!ms) return fail(ms.error());
    const char* name = layout == core::ViewLayout::kSingle ? "single" : layout == core::ViewLayout::kQuad ? "quad" : "side_by_side";
    json << (first ? "\n" : ",\n") << "    {\"layout\": \"" << name << "\", \"views\": " << core::view_count(layout)
         << ", \"full_frame_ms\": " << num(ms.value()) << "}";
    std::fprintf(stderr, "views %s: %.1f ms\n", name, ms.value());
    first = false;
  }
  auto one_view_moved = time_update(*thread.value(), tp, layout_scene(core::ViewLayout::kQuad), [](core::Scene s, int i) {
    core::orbit(s.extra_views[2].camera, 0.01 * (i + 1), 0.0);
    return s;
  }, size, frames, 90004);
  if (!one_view_moved) return fail(one_view_moved.error());
  json << "\n  ],\n  \"quad_one_view_moved_ms\": " << num(one_view_moved.value()) << "\n}\n";
  std::fprintf(stderr, "quad, one view moved: %.1f ms\n", one_view_moved.value());

  if (out_path.empty()) {
    std::cout << json.str();
    return 0;
  }
  std::ofstream file(out_path);
  file << json.str();
  return file ? 0 : fail(core::make_error(core::ErrorCode::kIo, "cannot write " + out_path));
}
