// Large-data benchmark (issue #9 point 7): a generated 16-bit volume, rendered (1) with no GPU
// budget and (2) with the GPU budget at 1/4 of the data (bricked, LRU), measuring time to first
// frame, time until the pyramid serves interactive frames, interactive frames/s, time to a
// full-resolution still after interaction, GPU bytes held and peak RSS, as JSON (--out FILE or
// stdout). The default run is small so it stays well under 20 s on llvmpipe (the JSON records
// the size); --full runs the thesis-size case: 2048 x 2048 x 256 u16 (2 GiB).
// Each case also paints one select stroke across the view centre (issue #9 point 5: on the
// budgeted case the volume is bricked and the stroke runs over its working box) and draws the
// tinted still.
// Host budget (issue #9 point 3): a third case, run first, writes the same volume as a one-level OME-Zarr
// array chunk by chunk (never whole in memory) and opens it through a DatasetStore whose host
// budget is 1/4 of the data: the timepoint is streamed, drawn in bricks read from disk into a
// host brick cache under the same quarter; the JSON reports the peak host brick bytes and the
// peak RSS reached before the in-memory volume of the other cases is generated. Its first frame
// culls empty bricks by the open pass's range grid; its interactive frames use the coarse levels the
// same open pass made (source_survey.hpp); the background build from the stream that it replaces
// (streamed_pyramid.hpp, a second full read) is timed alone for comparison.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <glm/vector_relational.hpp>

#include "core/camera.hpp"
#include "io/dataset_store.hpp"
#include "io/open_dataset.hpp"
#include "render/default_scene.hpp"
#include "render/render_thread.hpp"
#include "render/streamed_pyramid.hpp"
#include "segment/channel_calc.hpp"
#include "segment/live_selection.hpp"

using namespace fluocast;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // KiB on Linux
}

std::size_t rss_bytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return static_cast<std::size_t>(std::stoull(line.substr(6))) * 1024;
  }
  return 0;
}

// Separable blobs (cheap to generate at 1G voxels): a train of bumps per axis with empty gaps, so
// some bricks are empty under the default threshold. 12-bit values.
struct Blobs {
  std::vector<float> fx, fy, fz;
  explicit Blobs(glm::ivec3 dims) : fx(bumps(dims.x, 96)), fy(bumps(dims.y, 80)), fz(bumps(dims.z, 48)) {}
  static std::vector<float> bumps(int n, int period) {
    std::vector<float> f(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      const int phase = i % period;
      const double u = static_cast<double>(phase) / period;
      f[static_cast<std::size_t>(i)] = u < 0.6 ? static_cast<float>(std::sin(u / 0.6 * 3.14159265)) : 0.0f;
    }
    return f;
  }
  float yz(int y, int z) const { return fy[static_cast<std::size_t>(y)] * fz[static_cast<std::size_t>(z)] * 4095.0f; }
  std::uint16_t at(int x, float yz_value) const { return static_cast<std::uint16_t>(fx[static_cast<std::size_t>(x)] * yz_value); }
};

std::shared_ptr<core::Timepoint> generate(glm::ivec3 dims) {
  const Blobs blobs(dims);
  auto volume = std::make_shared<core::Volume>(dims, core::DataType::kU16, glm::dvec3(0.4, 0.4, 1.0));
  auto v = volume->as<std::uint16_t>();
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y) {
      const float yz = blobs.yz(y, z);
      const std::size_t row = volume->index(0, y, z);
      for (int x = 0; x < dims.x; ++x) v[row + static_cast<std::size_t>(x)] = blobs.at(x, yz);
    }
  volume->compute_range();
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(std::move(volume));
  return tp;
}

// The same volume as a one-level OME-Zarr image (z, y, x in µm, the generated voxel size, so the
// streamed case has the in-memory cases' geometry; raw 64^3 chunks), written chunk by chunk.
bool write_zarr(const std::filesystem::path& image, glm::ivec3 dims) {
  constexpr int kChunk = 64;
  std::error_code ec;
  const std::filesystem::path dir = image / "0";
  std::filesystem::create_directories(dir, ec);
  if (ec) return false;
  std::ofstream(image / ".zgroup") << "{\"zarr_format\": 2}";
  std::ofstream(image / ".zattrs")
      << "{\"multiscales\": [{\"version\": \"0.4\", \"axes\": [{\"name\": \"z\", \"type\": \"space\", \"unit\": "
         "\"micrometer\"}, {\"name\": \"y\", \"type\": \"space\", \"unit\": \"micrometer\"}, {\"name\": \"x\", "
         "\"type\": \"space\", \"unit\": \"micrometer\"}], \"datasets\": [{\"path\": \"0\", "
         "\"coordinateTransformations\": [{\"type\": \"scale\", \"scale\": [1.0, 0.4, 0.4]}]}]}]}";
  std::ofstream(dir / ".zarray") << "{\"zarr_format\": 2, \"shape\": [" << dims.z << ", " << dims.y << ", " << dims.x
                                  << "], \"chunks\": [" << kChunk << ", " << kChunk << ", " << kChunk
                                  << "], \"dtype\": \"<u2\", \"compressor\": null, \"fill_value\": 0, "
                                     "\"order\": \"C\", \"filters\": null}";
  const Blobs blobs(dims);
  std::vector<std::uint16_t> chunk(static_cast<std::size_t>(kChunk) * kChunk * kChunk);
  for (int cz = 0; cz * kChunk < dims.z; ++cz)
    for (int cy = 0; cy * kChunk < dims.y; ++cy)
      for (int cx = 0; cx * kChunk < dims.x; ++cx) {
        std::fill(chunk.begin(), chunk.end(), 0);  // edge chunks are padded, as zarr does
        for (int z = 0; z < kChunk && cz * kChunk + z < dims.z; ++z)
          for (int y = 0; y < kChunk && cy * kChunk + y < dims.y; ++y) {
            const float yz = blobs.yz(cy * kChunk + y, cz * kChunk + z);
            for (int x = 0; x < kChunk && cx * kChunk + x < dims.x; ++x) {
              chunk[(static_cast<std::size_t>(z) * kChunk + y) * kChunk + x] = blobs.at(cx * kChunk + x, yz);
            }
          }
        std::ofstream out(dir / (std::to_string(cz) + "." + std::to_string(cy) + "." + std::to_string(cx)), std::ios::binary);
        out.write(reinterpret_cast<const char*>(chunk.data()), static_cast<std::streamsize>(chunk.size() * 2));
        if (!out) return false;
      }
  return true;
}

using ImageResult = core::Result<std::shared_ptr<const render::RenderedImage>>;

ImageResult render(render::RenderThread& thread, const std::shared_ptr<const core::Timepoint>& tp, const core::Scene& scene,
                   int size, bool interactive) {
  auto promise = std::make_shared<std::promise<ImageResult>>();
  auto future = promise->get_future();
  render::RenderJob job;
  job.timepoint = tp;
  job.scene = scene;
  job.width = job.height = size;
  job.interactive = interactive;
  job.on_done = [promise](ImageResult r) { promise->set_value(std::move(r)); };
  thread.submit(1, std::move(job));
  return future.get();
}

struct CaseResult {
  std::string name;
  std::size_t gpu_budget_mb = 0;
  std::size_t host_brick_cache_mb = 0;  // the streamed case: host bytes for bricks read from disk
  int loader_threads = 2;               // streamed bricks: loader threads (0 = read on the render thread)
  int brick_size = 0;                   // > 0: every volume forced into bricks of this core edge (--brick-size)
  double first_frame_ms = 0, pyramid_ready_ms = -1, interactive_fps = 0, still_ms = 0;
  int interactive_level = 0, interactive_frames = 0;
  int first_interactive_level = -1;  // the level of the first interactive frame after the first still
  // The first frame alone: bricks read from disk (streamed), uploaded and culled.
  std::uint64_t first_host_reads = 0, first_uploads = 0, first_culled = 0;
  double stroke_ms = -1, tinted_first_ms = -1, tinted_still_ms = -1;  // first: includes the tint shader's compile
  std::size_t stroke_selected = 0;
  int stroke_iterations = 0;
  std::string stroke_error;  // e.g. a working box over the budget: reported, not fatal
  render::RenderStats stats;
  std::string error;
};

// One short select stroke across the centre of a top view (a stroke on the oblique still view
// sweeps a slanted cylinder through the whole depth, whose working box would be most of the volume).
core::Result<segment::SelectionOutcome> paint(render::RenderThread& thread, const std::shared_ptr<const core::Timepoint>& tp,
                                              const core::Scene& scene, int size) {
  segment::StrokeSpec spec;
  spec.timepoint = tp;
  spec.tf = scene.channels[0];
  spec.request.type = segment::BrushType::kSelect;
  spec.request.brush.inner_radius_px = 0.01 * size;
  spec.request.brush.outer_radius_px = 0.02 * size;
  spec.request.brush.seed_threshold = 0.1;
  spec.request.brush.iterations = 20;
  spec.request.brush.scale_iterations_with_size = false;
  spec.request.viewport = {size, size};
  const core::Volume& v = *tp->channels[0];
  spec.request.camera = core::standard_camera(core::StandardView::kTop, glm::dvec3(v.dims()) * v.spacing_um(), 1.0,
                                              scene.view.camera.projection);
  for (int i = 0; i <= 8; ++i) spec.request.points.push_back({{0.48 + 0.005 * i, 0.5}, 0.5});
  auto promise = std::make_shared<std::promise<core::Result<segment::SelectionOutcome>>>();
  auto future = promise->get_future();
  thread.submit_compute(1, segment::make_stroke_job(std::move(spec), nullptr, [promise](core::Result<segment::SelectionOutcome> r) {
    promise->set_value(std::move(r));
  }));
  return future.get();
}

// A case's render thread (its log dropped) and the view every case starts from.
core::Result<std::unique_ptr<render::RenderThread>> start_quiet(render::RenderThreadOptions options) {
  options.log = [](std::string_view) {};
  return render::RenderThread::start(options);
}

core::Scene starting_scene(const core::DatasetInfo& info) {
  core::Scene scene = render::make_default_scene(info, 1.0);
  core::orbit(scene.view.camera, 0.3, 0.5);
  scene.channels[0].low_threshold = 0.05f;
  return scene;
}

CaseResult run_case(const std::string& name, std::size_t budget_mb, const std::shared_ptr<const core::Timepoint>& tp,
                    const core::DatasetInfo& info, int size, int frames, double seconds, std::size_t host_brick_cache_mb = 256,
                    int loader_threads = 2, int brick_size = 0) {
  CaseResult r;
  r.name = name;
  r.gpu_budget_mb = budget_mb;
  r.host_brick_cache_mb = host_brick_cache_mb;
  r.loader_threads = loader_threads;
  r.brick_size = brick_size;
  render::RenderThreadOptions options;
  options.gpu_budget_mb = budget_mb;
  options.host_brick_cache_mb = host_brick_cache_mb;
  options.brick_loader_threads = loader_threads;
  options.brick_size = brick_size;
  auto thread = start_quiet(options);
  if (!thread) {
    r.error = thread.error().message;
    return r;
  }
  core::Scene scene = starting_scene(info);
  auto start = Clock::now();
  auto first = render(*thread.value(), tp, scene, size, false);
  if (!first) {
    r.error = first.error().message;
    return r;
  }
  r.first_frame_ms = ms_since(start);
  {
    const render::RenderStats s = thread.value()->stats();
    r.first_host_reads = s.host_brick_reads;
    r.first_uploads = s.brick_uploads;
    r.first_culled = s.bricks_culled;
  }
  // Interaction: orbit; the first frames may still be full resolution while the pyramid builds.
  const int interactive_size = std::max(16, size / 2);
  start = Clock::now();
  const auto deadline = start + std::chrono::duration<double>(seconds);
  Clock::time_point measured_from = start;
  int measured = 0;
  while (Clock::now() < deadline && (measured < frames || r.pyramid_ready_ms < 0)) {
    core::orbit(scene.view.camera, 0.05, 0.0);
    ++scene.revision;
    auto image = render(*thread.value(), tp, scene, interactive_size, true);
    if (!image) {
      r.error = image.error().message;
      return r;
    }
    if (r.first_interactive_level < 0) r.first_interactive_level = image.value()->level;
    if (image.value()->level > 0 && r.pyramid_ready_ms < 0) {
      r.pyramid_ready_ms = ms_since(start);
      measured_from = Clock::now();
      measured = 0;
      r.interactive_level = image.value()->level;
      continue;
    }
    ++measured;
  }
  const double span_s = std::chrono::duration<double>(Clock::now() - measured_from).count();
  r.interactive_frames = measured;
  r.interactive_fps = span_s > 0 ? measured / span_s : 0.0;
  core::orbit(scene.view.camera, 0.1, 0.1);
  ++scene.revision;
  start = Clock::now();
  auto still = render(*thread.value(), tp, scene, size, false);
  if (!still) {
    r.error = still.error().message;
    return r;
  }
  r.still_ms = ms_since(start);
  start = Clock::now();
  auto painted = paint(*thread.value(), tp, scene, size);
  if (painted) {
    r.stroke_ms = ms_since(start);
    r.stroke_selected = painted->stats.selected_voxels;
    r.stroke_iterations = painted->iterations;
    for (double* ms : {&r.tinted_first_ms, &r.tinted_still_ms}) {
      core::orbit(scene.view.camera, 0.05, 0.0);
      ++scene.revision;
      start = Clock::now();
      auto tinted = render(*thread.value(), tp, scene, size, false);
      if (!tinted) {
        r.error = tinted.error().message;
        return r;
      }
      *ms = ms_since(start);
    }
  } else {
    r.stroke_error = painted.error().message;
  }
  r.stats = thread.value()->stats();
  // A line per case as it ends, so a long run (--full) that is stopped still tells what it measured.
  std::printf("[large-data] %s: first frame %.0f ms, interactive %.1f fps at level %d (pyramid after %.0f ms), still %.0f ms\n",
              r.name.c_str(), r.first_frame_ms, r.interactive_fps, r.interactive_level, r.pyramid_ready_ms, r.still_ms);
  std::fflush(stdout);
  return r;
}

// Empty-space skipping inside streamed bricks (issue #9 p1/p3): full-resolution frames of the
// streamed timepoint (no pyramid) while the camera orbits, with every brick held by the brick
// caches after the first frame, so the frames time casting rather than reads. `skip` off is what
// streamed passes did before they had occupancy cells (whole-brick culling only); `count` runs
// the counting variant (the GPU rule: skips wherever a cell is empty) for the skipped samples.
struct SkipResult {
  std::string name;
  bool skip = false, count = false;
  int frames = 0;
  double frame_ms = 0;  // mean over the orbit frames (the first, reading bricks, excluded)
  render::RenderStats stats;  // over the orbit frames
  std::string error;
};

SkipResult run_skip_case(const std::string& name, const std::shared_ptr<const core::Timepoint>& tp,
                         const core::DatasetInfo& info, int size, int frames, bool skip, bool count, std::size_t cache_mb) {
  SkipResult r;
  r.name = name;
  r.skip = skip;
  r.count = count;
  render::RenderThreadOptions options;
  options.gpu_budget_mb = cache_mb;
  options.host_brick_cache_mb = cache_mb;
  options.multiresolution = false;
  options.skip_empty_space = skip;
  options.count_skipped_samples = count;
  auto thread = start_quiet(options);
  if (!thread) {
    r.error = thread.error().message;
    return r;
  }
  core::Scene scene = starting_scene(info);
  // Two frames first: bricks read and uploaded, shaders compiled, the grid built.
  for (int warm = 0; warm < 2; ++warm) {
    auto first = render(*thread.value(), tp, scene, size, true);
    if (!first) {
      r.error = first.error().message;
      return r;
    }
  }
  const render::RenderStats before = thread.value()->stats();
  const auto start = Clock::now();
  for (int i = 0; i < frames; ++i) {
    core::orbit(scene.view.camera, 0.05, 0.0);
    ++scene.revision;
    auto image = render(*thread.value(), tp, scene, size, true);
    if (!image) {
      r.error = image.error().message;
      return r;
    }
  }
  r.frames = frames;
  r.frame_ms = ms_since(start) / frames;
  const render::RenderStats after = thread.value()->stats();
  r.stats = after;
  r.stats.bricks_drawn = after.bricks_drawn - before.bricks_drawn;
  r.stats.brick_passes_skipping = after.brick_passes_skipping - before.brick_passes_skipping;
  r.stats.samples_skipped = after.samples_skipped - before.samples_skipped;
  r.stats.occupancy_builds = after.occupancy_builds - before.occupancy_builds;
  r.stats.occupancy_reuses = after.occupancy_reuses - before.occupancy_reuses;
  r.stats.host_brick_reads = after.host_brick_reads - before.host_brick_reads;
  std::printf("[large-data] %s: %.1f ms per full-resolution frame (%d frames), %llu of %llu brick passes skipping, "
              "%llu samples skipped, %llu grid builds, %llu reuses, %llu reads\n",
              name.c_str(), r.frame_ms, frames, static_cast<unsigned long long>(r.stats.brick_passes_skipping),
              static_cast<unsigned long long>(r.stats.bricks_drawn), static_cast<unsigned long long>(r.stats.samples_skipped),
              static_cast<unsigned long long>(r.stats.occupancy_builds), static_cast<unsigned long long>(r.stats.occupancy_reuses),
              static_cast<unsigned long long>(r.stats.host_brick_reads));
  std::fflush(stdout);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path;
  glm::ivec3 dims(256, 256, 64);
  int size = 128;
  int frames = 5;
  double seconds = 4.0;
  bool full = false;
  // Which cases run: the streamed case, the same with synchronous reads (the loader's gain) and the
  // two in-memory cases. --full leaves out the synchronous comparison: at 2 GiB it is another whole
  // streamed run that measures nothing the small run does not.
  std::string cases_arg;
  int brick_size = 0;  // --brick-size: the in-memory cases drawn in bricks of this edge (the bricked path's cost)
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
      out_path = argv[++i];
    } else if (std::strcmp(argv[i], "--full") == 0) {
      full = true;
      dims = {2048, 2048, 256};
      size = 1024;
      frames = 20;
      seconds = 60.0;
    } else if (std::strcmp(argv[i], "--dims") == 0 && i + 1 < argc) {
      if (std::sscanf(argv[++i], "%dx%dx%d", &dims.x, &dims.y, &dims.z) != 3 || glm::any(glm::lessThan(dims, glm::ivec3(2))) ||
          glm::any(glm::greaterThan(dims, glm::ivec3(8192)))) {
        std::cerr << "large_data_bench: --dims wants XxYxZ, each 2..8192\n";
        return 2;
      }
    } else if (std::strcmp(argv[i], "--size") == 0 && i + 1 < argc) {
      size = std::clamp(std::atoi(argv[++i]), 16, 4096);
    } else if (std::strcmp(argv[i], "--frames") == 0 && i + 1 < argc) {
      frames = std::max(1, std::atoi(argv[++i]));
    } else if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--cases") == 0 && i + 1 < argc) {
      cases_arg = argv[++i];
    } else if (std::strcmp(argv[i], "--brick-size") == 0 && i + 1 < argc) {
      brick_size = std::clamp(std::atoi(argv[++i]), 0, 4096);
    } else {
      std::cerr << "usage: large_data_bench [--full] [--dims XxYxZ] [--size N] [--frames N] [--seconds S] "
                   "[--cases streamed,synchronous,memory,skipping] [--brick-size N] [--out FILE]\n";
      return 2;
    }
  }
  bool run_streamed = true, run_synchronous = !full, run_memory = true, run_skipping = !full;
  if (!cases_arg.empty()) {
    run_streamed = run_synchronous = run_memory = run_skipping = false;
    std::istringstream list(cases_arg);
    for (std::string item; std::getline(list, item, ',');) {
      if (item == "streamed") {
        run_streamed = true;
      } else if (item == "synchronous") {
        run_synchronous = true;
      } else if (item == "memory") {
        run_memory = true;
      } else if (item == "skipping") {
        run_skipping = true;
      } else {
        std::cerr << "large_data_bench: --cases takes streamed, synchronous, memory and skipping, comma-separated (got \"" << item
                  << "\")\n";
        return 2;
      }
    }
  }
  // The streamed case first, so its peak RSS is not the in-memory volume's.
  render::StreamedPyramidStats pyramid_stats;
  std::string pyramid_error;
  const std::size_t volume_bytes = static_cast<std::size_t>(dims.x) * dims.y * dims.z * 2;
  const std::size_t quarter_mb = std::max<std::size_t>(1, volume_bytes / 4 / (1024 * 1024));
  const std::filesystem::path zarr_dir =
      std::filesystem::temp_directory_path() / ("fluocast-large-data-" + std::to_string(::getpid()) + ".zarr");
  CaseResult streamed_case, synchronous_case;
  struct CalculationResult {
    double write_ms = -1, open_ms = -1, rss_growth_mb = 0, memory_ms = -1;
    std::size_t peak_buffer_bytes = 0, memory_result_bytes = 0;
    int slabs = 0;
    bool streamed = false;
    std::string error;
  } calc;
  std::size_t timepoint_cache_bytes = 0, host_budget_bytes = quarter_mb << 20;
  double streamed_open_ms = 0, streamed_peak_rss_mb = 0, streamed_rss_growth_mb = 0;
  int open_levels = 0;  // coarse levels the open pass made (kept), and their bytes
  std::size_t open_level_bytes = 0;
  bool streamed = false;
  streamed_case.name = "streamed_host_budget_quarter";
  std::vector<SkipResult> skip_results;
  if (run_streamed || run_synchronous || run_skipping) {
    const auto write_start = Clock::now();
    if (!write_zarr(zarr_dir, dims)) {
      streamed_case.error = "cannot write the zarr copy to the temporary folder";
    } else {
      std::printf("[large-data] zarr copy written in %.0f ms\n", ms_since(write_start));
      std::fflush(stdout);
      const std::size_t rss_before = rss_bytes();
      io::StoreOptions store_options;
      store_options.cache_bytes = host_budget_bytes;  // the host budget: a quarter of the data
      store_options.recycle_bytes = 0;
      // The open pass makes the coarse levels within the renderer's streamed-pyramid bound (half the
      // host brick cache), as fluocast serve sets it.
      store_options.open.streamed_levels_bytes = (quarter_mb << 20) / 2;
      io::DatasetStore store(store_options);
      const auto open_start = Clock::now();
      auto opened = store.open(zarr_dir.string());
      streamed_open_ms = ms_since(open_start);
      std::printf("[large-data] streamed timepoint opened (range pass) in %.0f ms\n", streamed_open_ms);
      std::fflush(stdout);
      auto stp = opened ? opened.value()->timepoint(0) : core::Result<std::shared_ptr<const core::Timepoint>>(opened.error());
      if (!stp) {
        streamed_case.error = stp.error().message;
      } else {
        streamed = stp.value()->channels.front()->is_streamed();
        for (const auto& level : stp.value()->levels) {
          if (level.empty()) continue;
          ++open_levels;
          for (const auto& channel : level) open_level_bytes += channel->byte_size();
        }
        std::printf("[large-data] the open pass made %d coarse levels (%zu B)\n", open_levels, open_level_bytes);
        std::fflush(stdout);
        core::DatasetInfo sinfo = opened.value()->info();
        sinfo.voxel_size_um = {0.4, 0.4, 1.0};
        if (run_streamed) {
          streamed_case = run_case("streamed_host_budget_quarter", quarter_mb, stp.value(), sinfo, size, frames, seconds,
                                   quarter_mb);
        }
        // The same with every brick read on the render thread when first drawn (no loader): the
        // loader's gain, measured under the same machine load.
        if (run_synchronous) {
          synchronous_case = run_case("streamed_synchronous_reads", quarter_mb, stp.value(), sinfo, size, frames, seconds,
                                      quarter_mb, 0);
        }
        if (run_skipping) {
          // Brick caches that hold every brick (the volume plus the aprons): frames time casting.
          const std::size_t cache_mb = volume_bytes * 2 / (1024 * 1024) + 16;
          skip_results.push_back(run_skip_case("streamed_full_resolution_plain", stp.value(), sinfo, std::max(16, size / 2),
                                               frames, false, false, cache_mb));
          skip_results.push_back(run_skip_case("streamed_full_resolution_skipping", stp.value(), sinfo,
                                               std::max(16, size / 2), frames, true, false, cache_mb));
          skip_results.push_back(run_skip_case("streamed_full_resolution_skipping_counted", stp.value(), sinfo,
                                               std::max(16, size / 2), frames, true, true, cache_mb));
        }
        timepoint_cache_bytes = store.stats().cached_bytes;
        // The streamed pyramid alone, timed on this thread with the same bound (half the host brick
        // cache): the second full read the renderer's builder made before the open pass made the
        // levels (it still does for a timepoint opened without them), for comparison.
        if (run_streamed || run_synchronous) {
          render::StreamedPyramidOptions bounds;
          bounds.kept_bytes = (quarter_mb << 20) / 2;
          bounds.box_bytes = std::min(bounds.box_bytes, (quarter_mb << 20) / 4);
          auto built = render::build_streamed_pyramid(*stp.value(), bounds, {}, &pyramid_stats);
          if (!built) pyramid_error = built.error().message;
          std::printf("[large-data] streamed pyramid: %.0f ms, first kept level %d, %zu B kept, %llu boxes\n",
                      pyramid_stats.build_ms, pyramid_stats.first_kept, pyramid_stats.kept_bytes,
                      static_cast<unsigned long long>(pyramid_stats.boxes_read));
          std::fflush(stdout);
        }
      }
      // A channel calculation of the streamed channel (issue #9): A + A written slab by slab as a raw
      // NRRD, then opened streamed as fluocast opens a derived channel (its open pass: range, grid, levels).
      if (stp && (run_streamed || run_synchronous)) {
        const auto& channel = stp.value()->channels.front();
        const std::filesystem::path sum_path =
            std::filesystem::temp_directory_path() / ("fluocast-large-data-" + std::to_string(::getpid()) + "-sum.nrrd");
        const std::size_t rss_calc_before = rss_bytes();
        const auto calc_start = Clock::now();
        auto written = segment::write_calculation(sum_path, segment::ChannelOp::kAdd, *channel, channel.get());
        calc.write_ms = ms_since(calc_start);
        if (!written) {
          calc.error = written.error().message;
        } else {
          calc.peak_buffer_bytes = written->peak_buffer_bytes;
          calc.slabs = written->slabs;
          io::OpenOptions reopen;
          reopen.stream_above_bytes = volume_bytes - 1;
          reopen.streamed_levels_bytes = (quarter_mb << 20) / 2;
          const auto open_start2 = Clock::now();
          auto sum = io::open_dataset(sum_path.string(), reopen);
          auto sum_tp = sum ? sum.value()->timepoint(0) : core::Result<std::shared_ptr<const core::Timepoint>>(sum.error());
          calc.open_ms = ms_since(open_start2);
          if (!sum_tp) calc.error = sum_tp.error().message;
          if (sum_tp) calc.streamed = sum_tp.value()->channels.front()->is_streamed();
        }
        calc.rss_growth_mb = (static_cast<double>(rss_bytes()) - static_cast<double>(rss_calc_before)) / (1024.0 * 1024.0);
        std::error_code removed;
        std::filesystem::remove(sum_path, removed);
        std::printf("[large-data] streamed A + A: written in %.0f ms (%d slabs, %zu B held), reopened in %.0f ms\n",
                    calc.write_ms, calc.slabs, calc.peak_buffer_bytes, calc.open_ms);
        std::fflush(stdout);
      }
      streamed_peak_rss_mb = peak_rss_mb();
      streamed_rss_growth_mb = (static_cast<double>(rss_bytes()) - static_cast<double>(rss_before)) / (1024.0 * 1024.0);
    }
    std::error_code ec;
    std::filesystem::remove_all(zarr_dir, ec);
  }
  std::vector<CaseResult> results;
  double generate_ms = -1;
  if (run_memory) {
    const auto generate_start = Clock::now();
    std::shared_ptr<const core::Timepoint> tp = generate(dims);
    generate_ms = ms_since(generate_start);
    core::DatasetInfo info;
    info.name = "generated";
    info.dims = dims;
    info.channel_count = 1;
    info.timepoint_count = 1;
    info.type = core::DataType::kU16;
    info.voxel_size_um = tp->channels[0]->spacing_um();
    info.channels.resize(1);
    // The same calculation in memory (what a streamed channel could not do before): the whole result is held.
    {
      const auto calc_start = Clock::now();
      auto sum = segment::calculate(segment::ChannelOp::kAdd, *tp->channels[0], tp->channels[0].get());
      calc.memory_ms = ms_since(calc_start);
      if (sum) calc.memory_result_bytes = sum->byte_size();
    }
    results.push_back(run_case("no_budget", 0, tp, info, size, frames, seconds, 256, 2, brick_size));
    results.push_back(run_case("gpu_budget_quarter", quarter_mb, tp, info, size, frames, seconds, 256, 2, brick_size));
  }
  const std::size_t data_bytes = volume_bytes;
  if (run_streamed) results.push_back(streamed_case);
  if (!synchronous_case.name.empty()) results.push_back(synchronous_case);
  const render::RenderStats& ss = streamed_case.stats;

  std::ostringstream j;
  j << "{\n  \"benchmark\": \"large_data\",\n  \"full\": " << (full ? "true" : "false") << ",\n";
  j << "  \"volume\": {\"dims\": [" << dims.x << ", " << dims.y << ", " << dims.z << "], \"dtype\": \"u16\", \"bytes\": "
    << data_bytes << ", \"generate_ms\": " << generate_ms << "},\n";
  j << "  \"image\": {\"still\": " << size << ", \"interactive\": " << std::max(16, size / 2) << "},\n";
  // Enforced: the streamed case's host bytes are the timepoint cache (the streamed timepoint holds
  // no voxels) plus the host brick cache, each counted; RSS is the process's, GL driver included.
  const bool enforced = run_streamed && streamed && streamed_case.error.empty() && ss.host_brick_peak_bytes <= host_budget_bytes &&
                        timepoint_cache_bytes <= host_budget_bytes;
  j << "  \"host_budget\": {\"enforced\": " << (enforced ? "true" : "false") << ", \"case\": \"streamed_host_budget_quarter\""
    << ", \"streamed\": " << (streamed ? "true" : "false") << ", \"budget_bytes\": " << host_budget_bytes
    << ", \"host_brick_cache_peak_bytes\": " << ss.host_brick_peak_bytes << ", \"host_brick_reads\": " << ss.host_brick_reads
    << ", \"timepoint_cache_bytes\": " << timepoint_cache_bytes << ", \"open_ms\": " << streamed_open_ms
    << ", \"open_pass_levels\": " << open_levels << ", \"open_pass_level_bytes\": " << open_level_bytes
    << ", \"peak_rss_mb\": " << streamed_peak_rss_mb << ", \"rss_growth_mb\": " << streamed_rss_growth_mb
    << ", \"note\": \"peak_rss_mb is the process peak while only the streamed case had run (before the in-memory volume "
       "of the other cases is generated), GL driver and llvmpipe textures included\"},\n";
  j << "  \"streamed_pyramid\": {\"build_ms\": " << pyramid_stats.build_ms << ", \"first_kept_level\": " << pyramid_stats.first_kept
    << ", \"kept_bytes\": " << pyramid_stats.kept_bytes << ", \"bound_bytes\": " << ((quarter_mb << 20) / 2)
    << ", \"boxes_read\": " << pyramid_stats.boxes_read << ", \"bytes_read\": " << pyramid_stats.bytes_read
    << ", \"peak_working_bytes\": " << pyramid_stats.peak_working_bytes << ", \"error\": \"" << pyramid_error
    << "\", \"note\": \"levels of the streamed timepoint built box by box from disk by a second full read, timed alone (the open pass now makes them: host_budget.open_pass_levels); levels finer than "
       "first_kept_level do not fit the bound (half the host brick cache) and are not kept; boxes of at most a quarter "
       "of the host brick cache (8 MiB at most, at least one chunk per 2x block)\"},\n";
  j << "  \"streamed_calculation\": {\"op\": \"add\", \"write_ms\": " << calc.write_ms << ", \"reopen_ms\": " << calc.open_ms
    << ", \"slabs\": " << calc.slabs << ", \"peak_buffer_bytes\": " << calc.peak_buffer_bytes
    << ", \"rss_growth_mb\": " << calc.rss_growth_mb << ", \"result_streamed\": " << (calc.streamed ? "true" : "false")
    << ", \"in_memory_ms\": " << calc.memory_ms << ", \"in_memory_result_bytes\": " << calc.memory_result_bytes
    << ", \"error\": \"" << calc.error << "\"},\n";
  j << "  \"streamed_skipping\": {\"note\": \"full-resolution interactive-size frames of the streamed timepoint while "
       "orbiting, every brick resident after the first frames; plain: whole-brick culling only (what streamed passes did "
       "before they had occupancy cells); skipping: the renderer's rule for this GL renderer; counted: the GPU rule with "
       "a shader counter (samples_skipped)\", \"runs\": [";
  for (std::size_t i = 0; i < skip_results.size(); ++i) {
    const SkipResult& r = skip_results[i];
    const auto& s = r.stats;
    j << (i ? ",\n" : "\n") << "    {\"name\": \"" << r.name << "\", \"skip\": " << (r.skip ? "true" : "false")
      << ", \"counted\": " << (r.count ? "true" : "false") << ", \"frames\": " << r.frames << ", \"frame_ms\": " << r.frame_ms
      << ", \"bricks_drawn\": " << s.bricks_drawn << ", \"brick_passes_skipping\": " << s.brick_passes_skipping
      << ", \"samples_skipped\": " << s.samples_skipped << ", \"occupancy_builds\": " << s.occupancy_builds
      << ", \"occupancy_reuses\": " << s.occupancy_reuses << ", \"host_brick_reads\": " << s.host_brick_reads
      << ", \"gl_errors\": " << s.gl_errors << ", \"error\": \"" << r.error << "\"}";
  }
  j << "\n  ]},\n";
  j << "  \"cases\": [";
  for (std::size_t i = 0; i < results.size(); ++i) {
    const CaseResult& r = results[i];
    const auto& s = r.stats;
    j << (i ? ",\n" : "\n") << "    {\"name\": \"" << r.name << "\", \"gpu_budget_mb\": " << r.gpu_budget_mb
      << ", \"host_brick_cache_mb\": " << r.host_brick_cache_mb << ", \"brick_size\": " << r.brick_size << ", \"host_brick_peak_bytes\": " << s.host_brick_peak_bytes
      << ", \"first_frame_ms\": " << r.first_frame_ms << ", \"first_frame_host_reads\": " << r.first_host_reads
      << ", \"first_frame_uploads\": " << r.first_uploads << ", \"first_frame_culled\": " << r.first_culled
      << ", \"pyramid_ready_ms\": " << r.pyramid_ready_ms
      << ", \"interactive_fps\": " << r.interactive_fps << ", \"interactive_frames\": " << r.interactive_frames
      << ", \"interactive_level\": " << r.interactive_level << ", \"first_interactive_level\": " << r.first_interactive_level << ", \"still_ms\": " << r.still_ms
      << ", \"stroke_ms\": " << r.stroke_ms << ", \"stroke_selected_voxels\": " << r.stroke_selected
      << ", \"stroke_iterations\": " << r.stroke_iterations << ", \"tinted_first_ms\": " << r.tinted_first_ms
      << ", \"tinted_still_ms\": " << r.tinted_still_ms
      << ", \"stroke_error\": \"" << r.stroke_error << "\""
      << ", \"bricked_frames\": " << s.bricked_frames << ", \"brick_uploads\": " << s.brick_uploads
      << ", \"brick_evictions\": " << s.brick_evictions << ", \"bricks_culled\": " << s.bricks_culled
      << ", \"gpu_bytes_textures\": " << s.texture_bytes << ", \"gpu_bytes_bricks_peak\": " << s.brick_peak_bytes
      << ", \"gpu_bytes_resident_end\": " << s.brick_bytes + s.texture_bytes
      << ", \"brick_loader\": {\"threads\": " << r.loader_threads << ", \"requests\": " << s.brick_loader_requests
      << ", \"prefetch_hits\": " << s.brick_loader_prefetch_hits << ", \"drops\": " << s.brick_loader_drops
      << ", \"waits\": " << s.brick_loader_waits << ", \"wait_ms\": " << static_cast<double>(s.brick_loader_wait_us) / 1000.0
      << ", \"host_brick_reads\": " << s.host_brick_reads << "}"
      << ", \"gl_errors\": " << s.gl_errors << ", \"error\": \"" << r.error << "\"}";
  }
  j << "\n  ],\n  \"peak_rss_mb\": " << peak_rss_mb() << "\n}\n";
  if (out_path.empty()) {
    std::cout << j.str();
  } else {
    std::ofstream(out_path) << j.str();
    std::cout << j.str();
  }
  for (const auto& r : results) {
    if (!r.error.empty()) return 1;
  }
  for (const auto& r : skip_results) {
    if (!r.error.empty()) return 1;
  }
  return 0;
}
