// `fluocast bench [render]`: render + JPEG encode timings of the ray caster on the demo or a
// dataset, with a slowly orbiting camera after warm-up, as JSON (stdout or --out FILE). Without
// --width/--height it measures 512² and 1024² (issue #2 point 11).
#include <charconv>
#include <fstream>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "app/commands.hpp"
#include "core/demo_dataset.hpp"
#include "io/open_dataset.hpp"
#include "render/default_scene.hpp"
#include "render/frame_benchmark.hpp"
#include "render/frame_setup.hpp"
#include "stream/jpeg_encoder.hpp"

namespace fluocast::app {

namespace {

constexpr const char* kBenchUsage =
    "usage: fluocast bench [render] (--demo | --dataset PATH) [options]\n"
    "  --demo                 the built-in procedural dataset (default when no --dataset)\n"
    "  --demo-dims XxYxZ      demo size (default 256x256x64)\n"
    "  --dataset PATH         a microscopy file or folder\n"
    "  --width W --height H   one image size (default: 512x512 and 1024x1024)\n"
    "  --mode mip|dvr         render mode (default dvr)\n"
    "  --sample-distance V    ray step in voxels of the finest axis (default 0.5)\n"
    "  --frames N             timed frames per size after one warm-up frame (default 10)\n"
    "  --max-seconds S        stop a size early after S seconds (default 30)\n"
    "  --quality Q            JPEG quality (default 90, 4:2:0 as in interactive streaming)\n"
    "  --out FILE             write the JSON here instead of stdout\n";

template <typename T>
std::optional<T> parse_number(std::string_view s) {
  T v{};
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

}  // namespace

std::optional<glm::ivec3> parse_demo_dims(std::string_view s);  // render_command.cpp

int run_bench(Args args, std::ostream& out, std::ostream& err) {
  bool demo = false;
  core::DemoOptions demo_options;
  std::string dataset_path;
  std::optional<int> width;
  std::optional<int> height;
  core::RenderMode mode = core::RenderMode::kDvr;
  float sample_distance = 0.5f;
  int frames = 10;
  double max_seconds = 30.0;
  int quality = 90;
  std::string out_path;
  std::size_t first = 0;
  if (!args.empty() && args[0] == "render") first = 1;
  for (std::size_t i = first; i < args.size(); ++i) {
    const std::string_view a = args[i];
    if (a == "--demo") {
      demo = true;
      continue;
    }
    if (a == "--help" || a == "-h") {
      out << kBenchUsage;
      return 0;
    }
    if (i + 1 >= args.size()) {
      err << "fluocast bench: unknown option or missing value: '" << a << "'\n" << kBenchUsage;
      return 2;
    }
    const std::string_view v = args[++i];
    bool ok = true;
    if (a == "--dataset") {
      dataset_path = std::string(v);
    } else if (a == "--out") {
      out_path = std::string(v);
    } else if (a == "--demo-dims") {
      auto dims = parse_demo_dims(v);
      ok = dims.has_value();
      if (ok) demo_options.dims = *dims;
      demo = true;
    } else if (a == "--mode") {
      ok = v == "mip" || v == "dvr";
      mode = v == "mip" ? core::RenderMode::kMip : core::RenderMode::kDvr;
    } else if (a == "--width" || a == "--height") {
      auto n = parse_number<int>(v);
      ok = n && *n >= 1 && *n <= render::kMaxImageSize;
      if (ok) (a == "--width" ? width : height) = *n;
    } else if (a == "--sample-distance") {
      auto d = parse_number<float>(v);
      ok = d && *d >= 0.05f && *d <= 10.0f;
      if (ok) sample_distance = *d;
    } else if (a == "--frames") {
      auto n = parse_number<int>(v);
      ok = n && *n >= 1 && *n <= 100000;
      if (ok) frames = *n;
    } else if (a == "--max-seconds") {
      auto d = parse_number<double>(v);
      ok = d && *d > 0.0;
      if (ok) max_seconds = *d;
    } else if (a == "--quality") {
      auto n = parse_number<int>(v);
      ok = n && *n >= 1 && *n <= 100;
      if (ok) quality = *n;
    } else {
      err << "fluocast bench: unknown option '" << a << "'\n" << kBenchUsage;
      return 2;
    }
    if (!ok) {
      err << "fluocast bench: invalid value '" << v << "' for " << a << "\n";
      return 2;
    }
  }
  if (demo && !dataset_path.empty()) {
    err << "fluocast bench: give --demo or --dataset, not both\n";
    return 2;
  }
  if (width.has_value() != height.has_value()) {
    err << "fluocast bench: give both --width and --height, or neither\n";
    return 2;
  }

  std::shared_ptr<core::Dataset> dataset;
  if (dataset_path.empty()) {
    dataset = core::make_demo_dataset(demo_options);
  } else {
    auto opened = io::open_dataset(dataset_path);
    if (!opened) {
      err << "fluocast bench: " << opened.error().message << "\n";
      return 1;
    }
    dataset = std::move(opened.value());
  }
  auto timepoint = dataset->timepoint(0);
  if (!timepoint) {
    err << "fluocast bench: " << timepoint.error().message << "\n";
    return 1;
  }
  render::RenderThreadOptions thread_options;
  thread_options.log = [&err](std::string_view line) { err << line << "\n"; };
  auto thread = render::RenderThread::start(thread_options);
  if (!thread) {
    err << "fluocast bench: " << thread.error().message << "\n";
    return 1;
  }
  auto encoder = stream::JpegEncoder::create();
  if (!encoder) {
    err << "fluocast bench: " << encoder.error().message << "\n";
    return 1;
  }
  stream::EncodeParams params;
  params.quality = quality;
  params.subsampling = stream::Subsampling::k420;

  std::vector<std::pair<int, int>> sizes;
  if (width) sizes.emplace_back(*width, *height);
  else sizes = {{512, 512}, {1024, 1024}};
  std::vector<render::BenchmarkResult> results;
  for (auto [w, h] : sizes) {
    core::Scene scene = render::make_default_scene(dataset->info(), static_cast<double>(w) / h);
    scene.view.mode = mode;
    scene.view.sample_distance_voxels = sample_distance;
    core::orbit(scene.view.camera, 0.3, 0.5);  // oblique, like an orbiting user
    render::BenchmarkOptions options;
    options.width = w;
    options.height = h;
    options.frames = frames;
    options.max_seconds = max_seconds;
    options.encode = [&](const render::RenderedImage& image) -> core::Result<std::size_t> {
      auto encoded = encoder->encode(stream::ImageView{image.width, image.height, image.bottom_up, image.rgba}, params);
      if (!encoded) return encoded.error();
      return encoded->jpeg->size();
    };
    auto r = render::run_frame_benchmark(*thread.value(), timepoint.value(), scene, options);
    if (!r) {
      err << "fluocast bench: " << r.error().message << "\n";
      return 1;
    }
    results.push_back(r.value());
  }
  const std::string json = render::benchmark_json(thread.value()->gpu_info(), dataset->info(), results);
  if (out_path.empty()) {
    out << json;
    return 0;
  }
  std::ofstream file(out_path);
  file << json;
  if (!file) {
    err << "fluocast bench: cannot write " << out_path << "\n";
    return 1;
  }
  return 0;
}

}  // namespace fluocast::app
