// `fluocast render`: headless rendering of one view with the same engine as `serve`, to PNG or
// JPEG. The demo or a dataset file; standard views; MIP or DVR; optional exact top-view fit
// (pixel (i,j) <-> voxel (i,j)).
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "app/commands.hpp"
#include "core/demo_dataset.hpp"
#include "io/open_dataset.hpp"
#include "render/default_scene.hpp"
#include "render/frame_setup.hpp"
#include "render/frame_benchmark.hpp"
#include "render/image_file.hpp"
#include "session/scene_json.hpp"
#include "stream/jpeg_encoder.hpp"

namespace fluocast::app {

namespace {

constexpr const char* kRenderUsage =
    "usage: fluocast render (--demo | --dataset PATH) --out FILE.png|FILE.jpg [options]\n"
    "  --demo                 the built-in procedural dataset (256x256x64, 3 channels)\n"
    "  --demo-dims XxYxZ      a smaller or larger demo (quick previews, tests)\n"
    "  --dataset PATH         a microscopy file or folder (TIFF, OME-TIFF, LSM, OIB/OIF, NRRD)\n"
    "  --timepoint T          timepoint to render (default 0)\n"
    "  --channel K            show only channel K (default: all channels)\n"
    "  --mode mip|dvr         render mode (default dvr)\n"
    "  --view top|bottom|front|back|left|right   standard view (default top)\n"
    "  --projection ortho|perspective            (default ortho)\n"
    "  --fit exact            orthographic top view covering exactly the x-y extent;\n"
    "                         default size = dims, pixel (i,j) = voxel (i,j)\n"
    "  --width W --height H   image size in pixels (default 1024 x 1024)\n"
    "  --sample-distance V    ray step in voxels of the finest axis (default 0.5)\n"
    "  --raw                  16-bit PNG of the raw maximum voxel values of --channel K (default 0)\n"
    "                         along the view axis: no transfer function, no tone mapping; samples\n"
    "                         one per voxel along the axis, so with --view top --fit exact pixel\n"
    "                         (i,j) is the max-projection of voxel column (i,j)\n"
    "  --quality Q            JPEG quality 1..100 (default 95, 4:4:4)\n"
    "  --scene FILE.json      the Scene in protobuf JSON (as --print-scene writes it): its channels,\n"
    "                         groups, view and camera; --mode, --view, --channel, --timepoint and\n"
    "                         --sample-distance given explicitly still override it\n"
    "  --print-scene          write the scene that would be rendered as JSON to stdout (no --out)\n"
    "  --out FILE             .png (RGBA8) or .jpg/.jpeg\n";

std::optional<int> parse_int(std::string_view s) {
  int v = 0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<double> parse_double(std::string_view s) {
  try {
    std::size_t used = 0;
    const double v = std::stod(std::string(s), &used);
    if (used != s.size()) return std::nullopt;
    return v;
  } catch (...) {
    return std::nullopt;
  }
}

}  // namespace

// "XxYxZ" with each axis in 2..2048; shared with `fluocast bench`.
std::optional<glm::ivec3> parse_demo_dims(std::string_view s) {
  glm::ivec3 d{0};
  int axis = 0;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= s.size(); ++i) {
    if (i == s.size() || s[i] == 'x') {
      if (axis > 2) return std::nullopt;
      auto n = parse_int(s.substr(start, i - start));
      if (!n || *n < 2 || *n > 2048) return std::nullopt;
      d[axis++] = *n;
      start = i + 1;
    }
  }
  if (axis != 3) return std::nullopt;
  return d;
}

namespace {

std::optional<core::StandardView> parse_view(std::string_view s) {
  if (s == "top") return core::StandardView::kTop;
  if (s == "bottom") return core::StandardView::kBottom;
  if (s == "front") return core::StandardView::kFront;
  if (s == "back") return core::StandardView::kBack;
  if (s == "left" || s == "side") return core::StandardView::kLeft;
  if (s == "right") return core::StandardView::kRight;
  return std::nullopt;
}

bool ends_with(const std::string& s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  for (std::size_t i = 0; i < suffix.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + i])) != suffix[i]) return false;
  }
  return true;
}

struct RenderArgs {
  bool demo = false;
  core::DemoOptions demo_options;
  std::string dataset;
  int timepoint = 0;
  std::optional<int> channel;
  core::RenderMode mode = core::RenderMode::kDvr;
  core::StandardView view = core::StandardView::kTop;
  core::Projection projection = core::Projection::kOrthographic;
  bool fit_exact = false;
  std::optional<int> width;
  std::optional<int> height;
  std::optional<float> sample_distance;
  bool raw = false;
  int quality = 95;
  std::string out;
  std::string scene_file;
  bool print_scene = false;
  bool mode_given = false;
  bool view_given = false;
  bool timepoint_given = false;
};

// Parses `args`; on failure writes the reason to err and returns nullopt.
std::optional<RenderArgs> parse(Args args, std::ostream& err) {
  RenderArgs r;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string_view a = args[i];
    auto value = [&]() -> std::optional<std::string_view> {
      if (i + 1 >= args.size()) {
        err << "fluocast render: " << a << " needs a value\n";
        return std::nullopt;
      }
      return args[++i];
    };
    auto bad = [&](std::string_view v) {
      err << "fluocast render: invalid value '" << v << "' for " << a << "\n";
      return std::nullopt;
    };
    if (a == "--demo") {
      r.demo = true;
    } else if (a == "--raw") {
      r.raw = true;
    } else if (a == "--print-scene") {
      r.print_scene = true;
    } else if (a == "--help" || a == "-h") {
      err << kRenderUsage;
      return std::nullopt;
    } else if (a == "--dataset" || a == "--out" || a == "--mode" || a == "--view" || a == "--projection" || a == "--fit" ||
               a == "--timepoint" || a == "--channel" || a == "--width" || a == "--height" || a == "--sample-distance" ||
               a == "--quality" || a == "--demo-dims" || a == "--scene") {
      auto v = value();
      if (!v) return std::nullopt;
      r.mode_given |= a == "--mode";
      r.view_given |= a == "--view" || a == "--projection" || a == "--fit";
      r.timepoint_given |= a == "--timepoint";
      if (a == "--dataset") {
        r.dataset = std::string(*v);
      } else if (a == "--scene") {
        r.scene_file = std::string(*v);
      } else if (a == "--demo-dims") {
        auto dims = parse_demo_dims(*v);
        if (!dims) return bad(*v);
        r.demo = true;
        r.demo_options.dims = *dims;
      } else if (a == "--out") {
        r.out = std::string(*v);
      } else if (a == "--mode") {
        if (*v == "mip") r.mode = core::RenderMode::kMip;
        else if (*v == "dvr") r.mode = core::RenderMode::kDvr;
        else return bad(*v);
      } else if (a == "--view") {
        auto view = parse_view(*v);
        if (!view) return bad(*v);
        r.view = *view;
      } else if (a == "--projection") {
        if (*v == "ortho" || *v == "orthographic") r.projection = core::Projection::kOrthographic;
        else if (*v == "perspective") r.projection = core::Projection::kPerspective;
        else return bad(*v);
      } else if (a == "--fit") {
        if (*v != "exact") return bad(*v);
        r.fit_exact = true;
      } else if (a == "--sample-distance") {
        auto d = parse_double(*v);
        if (!d || !(*d >= 0.05 && *d <= 10.0)) return bad(*v);
        r.sample_distance = static_cast<float>(*d);
      } else {
        auto n = parse_int(*v);
        if (!n) return bad(*v);
        if (a == "--timepoint") r.timepoint = *n;
        else if (a == "--channel") r.channel = *n;
        else if (a == "--width") r.width = *n;
        else if (a == "--height") r.height = *n;
        else if (a == "--quality") r.quality = *n;
        if ((a == "--width" || a == "--height") && !(*n >= 1 && *n <= render::kMaxImageSize)) return bad(*v);
        if (a == "--quality" && !(*n >= 1 && *n <= 100)) return bad(*v);
        if ((a == "--timepoint" || a == "--channel") && *n < 0) return bad(*v);
      }
    } else {
      err << "fluocast render: unknown option '" << a << "'\n" << kRenderUsage;
      return std::nullopt;
    }
  }
  if (r.demo == !r.dataset.empty()) {
    err << "fluocast render: give exactly one of --demo and --dataset PATH\n" << kRenderUsage;
    return std::nullopt;
  }
  if (r.print_scene && r.out.empty()) return r;
  if (r.out.empty() || !(ends_with(r.out, ".png") || ends_with(r.out, ".jpg") || ends_with(r.out, ".jpeg"))) {
    err << "fluocast render: --out must name a .png, .jpg or .jpeg file\n";
    return std::nullopt;
  }
  if (r.raw && !ends_with(r.out, ".png")) {
    err << "fluocast render: --raw writes a 16-bit PNG; --out must end in .png\n";
    return std::nullopt;
  }
  if (r.fit_exact && (r.view != core::StandardView::kTop || r.projection != core::Projection::kOrthographic)) {
    err << "fluocast render: --fit exact needs --view top and an orthographic projection\n";
    return std::nullopt;
  }
  return r;
}

}  // namespace

int run_render(Args args, std::ostream& out, std::ostream& err) {
  auto parsed = parse(args, err);
  if (!parsed) return 2;
  const RenderArgs& a = *parsed;

  std::shared_ptr<core::Dataset> dataset;
  if (a.demo) {
    dataset = core::make_demo_dataset(a.demo_options);
  } else {
    auto opened = io::open_dataset(a.dataset);
    if (!opened) {
      err << "fluocast render: " << opened.error().message << "\n";
      return 1;
    }
    dataset = std::move(opened.value());
  }
  const core::DatasetInfo& info = dataset->info();
  std::optional<core::Scene> file_scene;
  if (!a.scene_file.empty()) {
    std::ifstream in(a.scene_file, std::ios::binary);
    std::ostringstream text;
    if (in) text << in.rdbuf();
    if (!in || in.bad()) {
      err << "fluocast render: cannot read the scene file " << a.scene_file << "\n";
      return 1;
    }
    auto parsed_scene = session::scene_from_json(text.str(), info.channel_count);
    if (!parsed_scene) {
      err << "fluocast render: " << a.scene_file << ": " << parsed_scene.error().message << "\n";
      return 1;
    }
    file_scene = std::move(parsed_scene.value());
  }
  const int timepoint_index = file_scene && !a.timepoint_given ? file_scene->timepoint : a.timepoint;
  if (timepoint_index >= info.timepoint_count) {
    err << "fluocast render: timepoint " << timepoint_index << " does not exist (the dataset has " << info.timepoint_count << ")\n";
    return 1;
  }
  if (a.channel && *a.channel >= info.channel_count) {
    err << "fluocast render: channel " << *a.channel << " does not exist (the dataset has " << info.channel_count << ")\n";
    return 1;
  }
  auto timepoint = dataset->timepoint(timepoint_index);
  if (!timepoint) {
    err << "fluocast render: " << timepoint.error().message << "\n";
    return 1;
  }
  int width = a.width.value_or(a.fit_exact ? info.dims.x : 1024);
  int height = a.height.value_or(a.fit_exact ? info.dims.y : 1024);
  if (a.fit_exact && !a.width && a.height) width = std::max(1, static_cast<int>(std::lround(double(height) * info.dims.x / info.dims.y)));
  if (a.fit_exact && a.width && !a.height) height = std::max(1, static_cast<int>(std::lround(double(width) * info.dims.y / info.dims.x)));
  const double aspect = static_cast<double>(width) / height;
  core::Scene scene = render::make_default_scene(info, aspect, a.view, a.projection);
  if (file_scene) {
    const core::Camera standard = scene.view.camera;
    scene = *file_scene;
    scene.timepoint = timepoint_index;
    if (a.view_given) scene.view.camera = standard;
    if (a.mode_given) scene.view.mode = a.mode;
  } else {
    scene.view.mode = a.mode;
  }
  const glm::dvec3 spacing = info.voxel_size_um;
  const double finest = std::min({spacing.x, spacing.y, spacing.z});
  if (a.sample_distance) {
    scene.view.sample_distance_voxels = *a.sample_distance;
  } else if (a.raw) {
    // One sample per voxel along the view axis, starting half a voxel inside the face: every
    // sample of an axis-aligned view sits on voxel centres.
    const bool along_z = a.view == core::StandardView::kTop || a.view == core::StandardView::kBottom;
    const bool along_y = a.view == core::StandardView::kFront || a.view == core::StandardView::kBack;
    const double axis_spacing = along_z ? spacing.z : along_y ? spacing.y : spacing.x;
    scene.view.sample_distance_voxels = static_cast<float>(std::clamp(axis_spacing / finest, 0.05, 10.0));
  }
  if (a.fit_exact) {
    // Exactly the x-y extent: ortho height = box height (the aspect gives the width).
    scene.view.camera.ortho_height_um = render::dataset_extent_um(info).y;
  }
  if (a.channel) {
    for (int c = 0; c < info.channel_count; ++c) scene.channels[static_cast<std::size_t>(c)].visible = c == *a.channel;
  }

  if (a.print_scene) {
    out << session::scene_to_json(scene, a.demo ? "demo" : a.dataset) << "\n";
    if (a.out.empty()) return 0;
  }

  render::RenderThreadOptions options;
  options.log = [&err](std::string_view line) { err << line << "\n"; };
  auto thread = render::RenderThread::start(options);
  if (!thread) {
    err << "fluocast render: " << thread.error().message << "\n";
    return 1;
  }
  const int raw_channel = a.raw ? a.channel.value_or(0) : -1;
  auto image = render::render_blocking(*thread.value(), timepoint.value(), scene, width, height, 0, raw_channel);
  if (!image) {
    err << "fluocast render: " << image.error().message << "\n";
    return 1;
  }
  const render::RenderedImage& img = *image.value();
  if (a.raw) {
    // Back to storage units: u8 0..255, u16 0..65535, f32 rounded and clamped to 0..65535.
    const core::DataType type = timepoint.value()->channels[static_cast<std::size_t>(raw_channel)]->type();
    const double to_storage = type == core::DataType::kU8 ? 255.0 : type == core::DataType::kU16 ? 65535.0 : 1.0;
    std::vector<std::uint16_t> values(img.raw.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
      values[i] = static_cast<std::uint16_t>(std::clamp(std::lround(img.raw[i] * to_storage), 0L, 65535L));
    }
    if (auto s = render::write_png_gray16(a.out, img.width, img.height, values, img.bottom_up); !s) {
      err << "fluocast render: " << s.error().message << "\n";
      return 1;
    }
  } else if (ends_with(a.out, ".png")) {
    if (auto s = render::write_png_rgba8(a.out, img.width, img.height, img.rgba, img.bottom_up); !s) {
      err << "fluocast render: " << s.error().message << "\n";
      return 1;
    }
  } else {
    auto encoder = stream::JpegEncoder::create();
    if (!encoder) {
      err << "fluocast render: " << encoder.error().message << "\n";
      return 1;
    }
    stream::EncodeParams params;
    params.quality = a.quality;
    params.subsampling = stream::Subsampling::k444;
    auto encoded = encoder->encode(stream::ImageView{img.width, img.height, img.bottom_up, img.rgba}, params);
    if (!encoded) {
      err << "fluocast render: " << encoded.error().message << "\n";
      return 1;
    }
    std::ofstream file(a.out, std::ios::binary);
    file.write(encoded->jpeg->data(), static_cast<std::streamsize>(encoded->jpeg->size()));
    if (!file) {
      err << "fluocast render: cannot write " << a.out << "\n";
      return 1;
    }
  }
  out << "wrote " << a.out << " (" << img.width << "x" << img.height << ", "
      << (a.mode == core::RenderMode::kMip ? "mip" : "dvr") << ", " << img.render_ms << " ms on "
      << thread.value()->gpu_info().renderer << ")\n";
  return 0;
}

}  // namespace fluocast::app
