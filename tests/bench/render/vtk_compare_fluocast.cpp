// The fluocast half of the side-by-side with VTK's vtkGPUVolumeRayCastMapper (issue #4 point 12;
// vtk_compare.py drives it and renders the VTK half). For one volume (channel 0 of the demo) and a
// transfer function both renderers can express exactly — a linear ramp of t over the saturation
// offsets (window and gamma at identity), opacity a = t corrected per step against one voxel of the
// finest axis, emission t (SPEC §2), or MIP of t — it:
//  - times fluocast over N frames of an orthographic camera orbiting slowly (after a warm-up frame),
//    each frame a full cast (the camera moves), wall time from submit to RGBA8 image in hand;
//  - renders the double-precision CPU twin (tests/reference) at 1/8 of the sample distance (or at
//    --reference-distance, so a sweep of sample distances shares one reference) for a few of those
//    camera poses: the reference both renderers are scored against (--reference-from DIR reads
//    the references an earlier run of the same sweep wrote there instead of rendering them again);
//  - writes into --out-dir: volume.u16 (x fastest, little-endian), reference_K.rgba and
//    fluocast_K.rgba (RGBA8, rows bottom-up) and fluocast.json (geometry, transfer function,
//    camera poses, timings, which poses have references).
// The box: VTK's volume spans voxel centre to voxel centre, fluocast's the whole voxels, so fluocast
// and the twin clip half a voxel off every face here and both render the same box.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "core/demo_dataset.hpp"
#include "reference/render/reference_raycaster.hpp"
#include "render/default_scene.hpp"
#include "render/frame_benchmark.hpp"

using namespace fluocast;

namespace {

using Clock = std::chrono::steady_clock;

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", std::isfinite(v) ? v : 999.0);  // 999 dB = identical
  return buf;
}

std::string vec(glm::dvec3 v) { return "[" + num(v.x) + ", " + num(v.y) + ", " + num(v.z) + "]"; }

// CPU time of the whole process (llvmpipe's rasterizer threads included), ms: on a shared machine
// less sensitive to other load than wall time.
double process_cpu_ms() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  auto ms = [](const timeval& t) { return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_usec) * 1e-3; };
  return ms(usage.ru_utime) + ms(usage.ru_stime);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

bool write_file(const std::filesystem::path& path, const void* data, std::size_t bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
  return static_cast<bool>(out);
}

int usage() {
  std::cerr << "usage: vtk_compare_fluocast --out-dir DIR [--mode dvr|mip] [--size N] [--frames N]\n"
               "       [--sample-distance VOXELS] [--reference-distance VOXELS] [--demo-dims XxYxZ]\n"
               "       [--references K] [--reference-from DIR] [--shader-dir DIR] [--no-skip]\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path out_dir;
  std::filesystem::path reference_from;
  core::RenderMode mode = core::RenderMode::kDvr;
  int size = 128;
  int frames = 5;
  int references = 2;
  float sample_distance = 0.5f;
  float reference_distance = 0.0f;  // 0: 1/8 of the sample distance
  core::DemoOptions demo;
  demo.dims = {64, 64, 16};
  render::RenderThreadOptions options;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (std::strcmp(argv[i], "--out-dir") == 0 && has_value) {
      out_dir = argv[++i];
    } else if (std::strcmp(argv[i], "--mode") == 0 && has_value) {
      const std::string m = argv[++i];
      if (m != "dvr" && m != "mip") return usage();
      mode = m == "mip" ? core::RenderMode::kMip : core::RenderMode::kDvr;
    } else if (std::strcmp(argv[i], "--size") == 0 && has_value) {
      size = std::clamp(std::atoi(argv[++i]), 8, 4096);
    } else if (std::strcmp(argv[i], "--frames") == 0 && has_value) {
      frames = std::clamp(std::atoi(argv[++i]), 1, 1000);
    } else if (std::strcmp(argv[i], "--references") == 0 && has_value) {
      references = std::clamp(std::atoi(argv[++i]), 1, 16);
    } else if (std::strcmp(argv[i], "--sample-distance") == 0 && has_value) {
      sample_distance = static_cast<float>(std::atof(argv[++i]));
      if (!(sample_distance >= 0.05f && sample_distance <= 16.0f)) {
        std::cerr << "vtk_compare_fluocast: --sample-distance wants 0.05..16 voxels\n";
        return 2;
      }
    } else if (std::strcmp(argv[i], "--reference-distance") == 0 && has_value) {
      reference_distance = static_cast<float>(std::atof(argv[++i]));
      if (!(reference_distance >= 0.01f && reference_distance <= 2.0f)) {
        std::cerr << "vtk_compare_fluocast: --reference-distance wants 0.01..2 voxels\n";
        return 2;
      }
    } else if (std::strcmp(argv[i], "--reference-from") == 0 && has_value) {
      reference_from = argv[++i];
    } else if (std::strcmp(argv[i], "--shader-dir") == 0 && has_value) {
      options.shader_dir = argv[++i];  // development: shaders from the source tree
    } else if (std::strcmp(argv[i], "--no-skip") == 0) {
      options.skip_empty_space = false;
    } else if (std::strcmp(argv[i], "--demo-dims") == 0 && has_value) {
      int x = 0, y = 0, z = 0;
      if (std::sscanf(argv[++i], "%dx%dx%d", &x, &y, &z) != 3 || std::min({x, y, z}) < 2 || std::max({x, y, z}) > 1024) {
        std::cerr << "vtk_compare_fluocast: --demo-dims wants XxYxZ, each 2..1024\n";
        return 2;
      }
      demo.dims = {x, y, z};
    } else {
      return usage();
    }
  }
  if (out_dir.empty()) return usage();
  if (reference_distance == 0.0f) reference_distance = sample_distance / 8.0f;
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::cerr << "vtk_compare_fluocast: cannot create the output folder: " << ec.message() << "\n";
    return 1;
  }
  auto fail = [](const core::Error& e) {
    std::cerr << "vtk_compare_fluocast: " << e.message << "\n";
    return 1;
  };

  // One channel: the demo's neurite channel (16-bit holding 12 bits), as VTK takes one component.
  auto demo_dataset = core::make_demo_dataset(demo);
  auto demo_tp = demo_dataset->timepoint(0);
  if (!demo_tp) return fail(demo_tp.error());
  const auto volume = demo_tp.value()->channels.at(0);
  core::DatasetInfo info = demo_dataset->info();
  info.channel_count = 1;
  info.channels.resize(1);
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(volume);
  const std::shared_ptr<const core::Timepoint> timepoint = tp;

  // The shared transfer function: t = clamp((x - o_low) / (o_high - o_low), 0, 1) with x = raw / max.
  core::Scene scene = render::make_default_scene(info, 1.0);
  scene.view.mode = mode;
  scene.view.sample_distance_voxels = sample_distance;
  auto& channel = scene.channels.at(0);
  channel.color = glm::vec3(1.0f);
  channel.offset_low = render::noise_floor_threshold(*volume);
  channel.offset_high = 0.8f;
  const glm::ivec3 dims = volume->dims();
  for (int a = 0; a < 3; ++a) {
    scene.view.clip.low[a] = 0.5f / static_cast<float>(dims[a]);
    scene.view.clip.high[a] = 1.0f - 0.5f / static_cast<float>(dims[a]);
  }
  core::orbit(scene.view.camera, 0.3, 0.5);

  auto thread = render::RenderThread::start(options);
  if (!thread) return fail(thread.error());

  // Frame 0 warms up (texture upload, shader compile); frames 1..N are timed.
  std::vector<core::Camera> poses;
  std::vector<double> wall_ms;
  std::vector<double> render_ms;
  std::vector<double> cpu_ms;
  // References at 1/8 of the sample distance for `references` timed poses spread over the orbit.
  std::vector<int> reference_poses;
  const int reference_count = std::min(references, frames);
  for (int k = 0; k < reference_count; ++k) {
    reference_poses.push_back(1 + (reference_count <= 1 ? 0 : k * (frames - 1) / (reference_count - 1)));
  }
  // Only the scored frames are kept: as in the server, where the encoder hands every frame back to
  // the image pool, the others return to it at once (keeping all of them made every frame allocate
  // and page-fault a new image, about a third of a small frame's CPU time).
  std::vector<std::shared_ptr<const render::RenderedImage>> images(static_cast<std::size_t>(frames) + 1);
  core::Scene s = scene;
  for (int i = 0; i <= frames; ++i) {
    if (i > 0) core::orbit(s.view.camera, 0.035, 0.0);
    s.revision = static_cast<std::uint64_t>(i + 1);
    const double cpu0 = process_cpu_ms();
    const auto t0 = Clock::now();
    auto image = render::render_blocking(*thread.value(), timepoint, s, size, size, 1);
    if (!image) return fail(image.error());
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    const double cpu = process_cpu_ms() - cpu0;
    poses.push_back(s.view.camera);
    if (std::find(reference_poses.begin(), reference_poses.end(), i) != reference_poses.end()) {
      images[static_cast<std::size_t>(i)] = image.value();
    }
    if (i > 0) {
      wall_ms.push_back(ms);
      render_ms.push_back(image.value()->render_ms);
      cpu_ms.push_back(cpu);
    }
  }

  std::ostringstream ref_json;
  for (std::size_t k = 0; k < reference_poses.size(); ++k) {
    const int pose = reference_poses[k];
    core::Scene r = scene;
    r.view.camera = poses[static_cast<std::size_t>(pose)];
    r.view.sample_distance_voxels = reference_distance;
    const std::string ref_name = "reference_" + std::to_string(k) + ".rgba";
    const auto r0 = Clock::now();
    reference::ReferenceImage reference;
    if (!reference_from.empty()) {
      // The same sweep (mode, size, poses, reference distance): the caller guarantees it.
      std::ifstream in(reference_from / ref_name, std::ios::binary);
      reference.rgba.resize(static_cast<std::size_t>(size) * size * 4);
      in.read(reinterpret_cast<char*>(reference.rgba.data()), static_cast<std::streamsize>(reference.rgba.size()));
      if (!in || in.peek() != std::char_traits<char>::eof()) {
        std::cerr << "vtk_compare_fluocast: " << (reference_from / ref_name).string() << " is not a " << size << "x"
                  << size << " RGBA8 reference\n";
        return 1;
      }
    } else {
      reference = reference::render_reference(*timepoint, r, size, size);
    }
    const double reference_s = std::chrono::duration<double>(Clock::now() - r0).count();
    const auto& ours = images[static_cast<std::size_t>(pose)]->rgba;
    const auto diff = reference::compare_rgba8(ours, reference.rgba);
    const std::string ours_name = "fluocast_" + std::to_string(k) + ".rgba";
    if (!write_file(out_dir / ref_name, reference.rgba.data(), reference.rgba.size()) ||
        !write_file(out_dir / ours_name, ours.data(), ours.size())) {
      std::cerr << "vtk_compare_fluocast: cannot write the images\n";
      return 1;
    }
    ref_json << (k == 0 ? "\n" : ",\n") << "    {\"pose\": " << pose << ", \"reference\": \"" << ref_name
             << "\", \"fluocast\": \"" << ours_name << "\", \"fluocast_psnr_db\": " << num(diff.psnr_db)
             << ", \"fluocast_max_abs\": " << num(diff.max_abs) << ", \"reference_seconds\": " << num(reference_s) << "}";
    std::fprintf(stderr, "pose %d: fluocast vs reference %.2f dB (reference %.1f s)\n", pose, diff.psnr_db, reference_s);
  }
  if (!write_file(out_dir / "volume.u16", volume->bytes().data(), volume->byte_size())) {
    std::cerr << "vtk_compare_fluocast: cannot write the volume\n";
    return 1;
  }

  const glm::dvec3 spacing = volume->spacing_um();
  const double finest = std::min({spacing.x, spacing.y, spacing.z});
  std::ostringstream json;
  json << "{\n  \"renderer\": \"" << thread.value()->gpu_info().renderer << "\",\n  \"mode\": \""
       << (mode == core::RenderMode::kMip ? "mip" : "dvr") << "\",\n  \"width\": " << size << ",\n  \"height\": " << size
       << ",\n  \"volume\": {\"file\": \"volume.u16\", \"dims\": [" << dims.x << ", " << dims.y << ", " << dims.z
       << "], \"spacing_um\": " << vec(spacing) << ", \"data_max\": " << num(volume->max_value())
       << "},\n  \"sample_distance_voxels\": " << num(sample_distance) << ",\n  \"sample_distance_um\": "
       << num(sample_distance * finest) << ",\n  \"opacity_unit_distance_um\": " << num(finest)
       << ",\n  \"reference_sample_distance_voxels\": " << num(reference_distance)
       << ",\n  \"ramp\": {\"offset_low\": " << num(channel.offset_low) << ", \"offset_high\": " << num(channel.offset_high)
       << "},\n  \"poses\": [";
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const core::Camera& c = poses[i];
    json << (i == 0 ? "\n" : ",\n") << "    {\"target\": " << vec(c.target) << ", \"forward\": " << vec(c.forward())
         << ", \"up\": " << vec(c.up()) << ", \"distance\": " << num(c.distance) << ", \"ortho_height_um\": "
         << num(c.ortho_height_um) << "}";
  }
  json << "\n  ],\n  \"fluocast\": {\"frames\": " << wall_ms.size() << ", \"frame_ms_median\": " << num(median(wall_ms))
       << ", \"render_ms_median\": " << num(median(render_ms)) << ", \"cpu_ms_median\": " << num(median(cpu_ms)) << "},\n  \"references\": [" << ref_json.str()
       << "\n  ]\n}\n";
  std::ofstream(out_dir / "fluocast.json") << json.str();
  std::fprintf(stderr, "fluocast: %.1f ms/frame (%.1f ms CPU) median over %zu frames\n", median(wall_ms), median(cpu_ms),
               wall_ms.size());
  return 0;
}
