// Labels on bricked volumes (issue #9 point 5, issue #8 overlays): a labelled volume forced into
// many small render bricks draws like the whole volume with label textures (DVR, MIP, MIP +
// shading, a highlighted ID, perspective) with no whole-volume texture; label bricks holding no
// label are never uploaded; a labelled volume twice the GPU budget draws within the budget; the
// live Brainbow job on a bricked channel publishes host IDs that draw like the whole path, and a
// Brainbow whose label volumes do not fit the budget is refused with a clear error; the components
// of a selection on a channel streamed from disk, kept as the painted bricks' IDs only, draw like
// the same components held whole, and so do the timepoints of a sparsely tracked set, whose
// timepoints the render thread labels by tiled Brainbow like the CPU twin (issue #9 p5).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <future>
#include <memory>
#include <optional>
#include <string>

#include <glm/vector_relational.hpp>
#include <gtest/gtest.h>

#include "core/dataset.hpp"
#include "label/label_textures.hpp"
#include "label/live_job.hpp"
#include "label/palette.hpp"
#include "label/selection_components.hpp"
#include "label/sparse_tracking.hpp"
#include "label/tiled_brainbow.hpp"
#include "reference/render/reference_raycaster.hpp"
#include "render/brick_layout.hpp"
#include "render/compute.hpp"
#include "render/default_scene.hpp"
#include "render/label_bricks.hpp"
#include "render/render_thread.hpp"
#include "segment/sparse_mask.hpp"
#include "synthetic_cells.hpp"
#include "tracking_series.hpp"

namespace fluocast::label {
namespace {

using namespace std::chrono_literals;
using ImageResult = core::Result<std::shared_ptr<const render::RenderedImage>>;

constexpr std::uint64_t kKey = 3;
constexpr int kBrick = 16;

std::unique_ptr<render::RenderThread> start(render::RenderThreadOptions options) {
  options.debug_context = true;
  options.log = [](std::string_view line) {
    if (line.find("GL error") != std::string_view::npos) ADD_FAILURE() << line;
  };
  auto thread = render::RenderThread::start(options);
  if (!thread) {
    ADD_FAILURE() << "render thread did not start: " << thread.error().message;
    return nullptr;
  }
  return std::move(thread.value());
}

ImageResult render(render::RenderThread& thread, std::shared_ptr<const core::Timepoint> tp, const core::Scene& scene,
                   int size) {
  auto promise = std::make_shared<std::promise<ImageResult>>();
  auto future = promise->get_future();
  render::RenderJob job;
  job.timepoint = std::move(tp);
  job.scene = scene;
  job.width = size;
  job.height = size;
  job.on_done = [promise](ImageResult r) { promise->set_value(std::move(r)); };
  thread.submit(kKey, std::move(job));
  if (future.wait_for(120s) != std::future_status::ready) return core::make_error(core::ErrorCode::kInternal, "timeout");
  return future.get();
}

core::Status run_compute(render::RenderThread& thread, render::ComputeJob job) {
  auto promise = std::make_shared<std::promise<core::Status>>();
  auto future = promise->get_future();
  auto inner = std::move(job.on_done);
  job.on_done = [promise, inner](core::Status s) {
    if (inner) inner(s);
    promise->set_value(std::move(s));
  };
  thread.submit_compute(kKey, std::move(job));
  if (future.wait_for(300s) != std::future_status::ready) {
    return core::make_error(core::ErrorCode::kInternal, "compute job timed out");
  }
  return future.get();
}

// What the test keeps on the render thread: the label colours (and, whole, the IDs texture).
struct TestLabels final : render::GpuResource {
  explicit TestLabels(LabelTextures t) : textures(std::move(t)) {}
  LabelTextures textures;
};

// Publishes `labels` on channel 0: host IDs drawn in bricks (`bricked`) or whole label textures.
core::Status publish(render::RenderThread& thread, std::shared_ptr<const LabelVolume> labels,
                     std::vector<Rgb8> lookup, bool bricked, std::uint32_t highlighted, bool mip_shaded) {
  render::ComputeJob job;
  job.slice = [=](render::ComputeContext& ctx) -> core::Result<bool> {
    auto textures = bricked ? LabelTextures::upload_colors(*labels, lookup) : LabelTextures::upload(*labels, lookup);
    if (!textures) return textures.error();
    ctx.set_overlay(0, {});  // the old textures die with the replaced resource
    auto resource = std::make_unique<TestLabels>(std::move(*textures));
    render::ChannelOverlay overlay;
    overlay.label_colors = resource->textures.colors_texture();
    overlay.labels = bricked ? 0 : resource->textures.ids_texture();
    if (bricked) {
      auto ids = render::HostLabelIds::dense(std::shared_ptr<const std::vector<std::uint32_t>>(labels, &labels->ids),
                                             labels->dims);
      if (!ids) return ids.error();
      overlay.label_bricks = std::move(*ids);
    }
    overlay.highlighted_label = highlighted;
    overlay.label_mip_shaded = mip_shaded;
    ctx.set_overlay(0, overlay);
    ctx.put_resource("test-labels", std::move(resource));
    return true;
  };
  return run_compute(thread, std::move(job));
}

struct Fixture {
  std::shared_ptr<core::Timepoint> tp;
  std::shared_ptr<const LabelVolume> labels;
  std::vector<Rgb8> lookup;
  core::DatasetInfo info;
};

// Touching cells over the whole volume; labels (the truth cells) only where x < 0.6 * dims.x, so
// the bricks beyond hold intensity without labels.
Fixture make_fixture(glm::ivec3 dims, int cells_x, int cells_y, bool sixteen_bit = false) {
  auto scene = reference::make_touching_cells(dims, cells_x, cells_y, 1, 11);
  auto rendered = reference::render_cells(scene);
  Fixture f;
  auto volume = std::make_shared<core::Volume>(dims, sixteen_bit ? core::DataType::kU16 : core::DataType::kU8,
                                               rendered.volume.spacing_um());
  const auto src = rendered.volume.as<const std::uint8_t>();
  for (std::size_t i = 0; i < volume->voxel_count(); ++i) {
    if (sixteen_bit) {
      volume->as<std::uint16_t>()[i] = static_cast<std::uint16_t>(src[i] * 257);
    } else {
      volume->as<std::uint8_t>()[i] = src[i];
    }
  }
  volume->compute_range();
  LabelVolume labels = rendered.truth;
  const int limit = static_cast<int>(dims.x * 0.6);
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = limit; x < dims.x; ++x) labels.ids[labels.index(x, y, z)] = 0;
  labels = compact_ids(labels);
  auto colors = assign_colors(labels, 5);
  EXPECT_TRUE(colors.ok());
  f.lookup = dense_color_lookup(*colors).value();
  f.labels = std::make_shared<const LabelVolume>(std::move(labels));
  f.tp = std::make_shared<core::Timepoint>();
  f.tp->channels.push_back(volume);
  f.info.dims = dims;
  f.info.channel_count = 1;
  f.info.timepoint_count = 1;
  f.info.type = volume->type();
  f.info.voxel_size_um = volume->spacing_um();
  f.info.channels.resize(1);
  return f;
}

void expect_close(const ImageResult& bricked, const ImageResult& whole, const std::string& name) {
  ASSERT_TRUE(bricked.ok()) << name << ": " << bricked.error().message;
  ASSERT_TRUE(whole.ok()) << name << ": " << whole.error().message;
  const auto diff = fluocast::reference::compare_rgba8(bricked.value()->rgba, whole.value()->rgba);
  double level = 0.0;
  for (std::size_t i = 0; i < whole.value()->rgba.size(); ++i) level += i % 4 != 3 ? whole.value()->rgba[i] : 0;
  level /= whole.value()->rgba.size() * 0.75;
  double bricked_level = 0.0;
  for (std::size_t i = 0; i < bricked.value()->rgba.size(); ++i) bricked_level += i % 4 != 3 ? bricked.value()->rgba[i] : 0;
  bricked_level /= bricked.value()->rgba.size() * 0.75;
  std::printf("[bricked labels] %-16s mean_abs %.3f max_abs %.0f psnr %.1f dB over8 %.4f (level %.1f, bricked %.1f)\n",
              name.c_str(), diff.mean_abs, diff.max_abs, diff.psnr_db, diff.fraction_over, level, bricked_level);
  EXPECT_GT(level, 2.0) << name << ": blank frame";
  EXPECT_GE(diff.psnr_db, 40.0) << name;
  EXPECT_LE(diff.mean_abs, 0.5) << name;
  EXPECT_LE(diff.fraction_over, 0.003) << name;
}

// Bricks of the layout whose texture box holds a label (brute force over voxels).
std::size_t occupied_bricks(const LabelVolume& labels, const render::BrickLayout& layout) {
  std::size_t n = 0;
  for (const auto& b : layout.bricks) {
    bool any = false;
    for (int z = b.tex_lo.z; z < b.tex_hi.z; ++z)
      for (int y = b.tex_lo.y; y < b.tex_hi.y; ++y)
        for (int x = b.tex_lo.x; x < b.tex_hi.x; ++x) any = any || labels.at(x, y, z) != 0;
    n += any ? 1 : 0;
  }
  return n;
}

TEST(BrickedLabels, OccupancyMatchesABruteForceCount) {
  const Fixture f = make_fixture({40, 36, 20}, 3, 3);
  const auto layout = render::make_brick_layout(f.info.dims, kBrick);
  auto dense = render::HostLabelIds::dense(std::shared_ptr<const std::vector<std::uint32_t>>(f.labels, &f.labels->ids),
                                           f.labels->dims);
  ASSERT_TRUE(dense);
  const auto occupied = render::label_brick_occupancy(**dense, layout);
  ASSERT_EQ(occupied.size(), layout.bricks.size());
  for (std::size_t b = 0; b < layout.bricks.size(); ++b) {
    const auto& brick = layout.bricks[b];
    bool any = false;
    for (int z = brick.tex_lo.z; z < brick.tex_hi.z; ++z)
      for (int y = brick.tex_lo.y; y < brick.tex_hi.y; ++y)
        for (int x = brick.tex_lo.x; x < brick.tex_hi.x; ++x) any = any || f.labels->at(x, y, z) != 0;
    EXPECT_EQ(occupied[b] != 0, any) << "brick " << b;
  }
  EXPECT_LT(occupied_bricks(*f.labels, layout), layout.bricks.size());
  // IDs of another size: nothing is occupied (the renderer draws no labels then).
  auto wrong = render::HostLabelIds::dense(std::make_shared<const std::vector<std::uint32_t>>(7, 1u), {7, 1, 1});
  ASSERT_TRUE(wrong);
  const auto none = render::label_brick_occupancy(**wrong, layout);
  EXPECT_TRUE(std::none_of(none.begin(), none.end(), [](std::uint8_t o) { return o != 0; }));
}

TEST(BrickedLabels, FramesEqualTheWholeLabelledFrames) {
  render::RenderThreadOptions bricked_options;
  bricked_options.brick_size = kBrick;
  auto bricked = start(bricked_options);
  auto whole = start({});
  ASSERT_TRUE(bricked && whole);
  const Fixture f = make_fixture({64, 48, 32}, 4, 3);
  core::Scene scene = render::make_default_scene(f.info, 1.0);
  scene.channels[0].low_threshold = 0.1f;
  constexpr int kSize = 64;

  // Unlabelled first: the labelled frame's extra uploads are its label bricks.
  ASSERT_TRUE(render(*bricked, f.tp, scene, kSize).ok());
  const auto plain = bricked->stats();

  struct Case {
    std::string name;
    core::RenderMode mode;
    core::Projection projection;
    double yaw, pitch;
    std::uint32_t highlighted;
    bool mip_shaded;
  };
  const Case cases[] = {
      {"dvr_top", core::RenderMode::kDvr, core::Projection::kOrthographic, 0.0, 0.0, 0, false},
      {"dvr_oblique", core::RenderMode::kDvr, core::Projection::kOrthographic, 0.5, 0.6, 0, false},
      {"mip_oblique", core::RenderMode::kMip, core::Projection::kOrthographic, 0.3, 0.8, 0, false},
      {"mip_shaded", core::RenderMode::kMip, core::Projection::kOrthographic, -0.4, 0.5, 0, true},
      {"dvr_highlight", core::RenderMode::kDvr, core::Projection::kOrthographic, 0.2, 0.4, 3, false},
      {"dvr_perspective", core::RenderMode::kDvr, core::Projection::kPerspective, -0.6, 0.4, 0, false},
  };
  bool first = true;
  for (const Case& c : cases) {
    ASSERT_TRUE(publish(*bricked, f.labels, f.lookup, true, c.highlighted, c.mip_shaded).ok()) << c.name;
    ASSERT_TRUE(publish(*whole, f.labels, f.lookup, false, c.highlighted, c.mip_shaded).ok()) << c.name;
    core::Scene s = render::make_default_scene(f.info, 1.0, core::StandardView::kTop, c.projection);
    s.channels = scene.channels;
    s.view.mode = c.mode;
    if (c.yaw != 0.0 || c.pitch != 0.0) core::orbit(s.view.camera, c.yaw, c.pitch);
    const auto before = bricked->stats();
    const auto b = render(*bricked, f.tp, s, kSize);
    const auto w = render(*whole, f.tp, s, kSize);
    expect_close(b, w, c.name);
    const auto after = bricked->stats();
    EXPECT_EQ(after.bricked_frames, before.bricked_frames + 1) << c.name << ": the labelled frame left the bricked path";
    if (first) {
      // Same camera as the unlabelled frame: the new uploads are label bricks, only occupied ones.
      const auto layout = render::make_brick_layout(f.info.dims, kBrick);
      const std::uint64_t label_uploads = after.brick_uploads - plain.brick_uploads;
      std::printf("[bricked labels] label bricks uploaded %llu of %zu (occupied %zu)\n",
                  static_cast<unsigned long long>(label_uploads), layout.bricks.size(),
                  occupied_bricks(*f.labels, layout));
      EXPECT_GT(label_uploads, 0u);
      EXPECT_LE(label_uploads, occupied_bricks(*f.labels, layout));
      first = false;
    }
    // The labelled frame really shows labels (differs from the unlabelled one).
  }
  const auto s = bricked->stats();
  EXPECT_EQ(s.texture_uploads, 0u) << "no whole-volume texture on the bricked side";
  EXPECT_EQ(s.texture_bytes, 0u);
  EXPECT_EQ(s.gl_errors, 0u);

  // The labels change the picture (so the comparison above is not of two unlabelled frames).
  render::ComputeJob clear;
  clear.slice = [](render::ComputeContext& ctx) -> core::Result<bool> {
    ctx.set_overlay(0, {});
    ctx.put_resource("test-labels", nullptr);
    return true;
  };
  ASSERT_TRUE(run_compute(*whole, std::move(clear)).ok());
  const auto unlabelled = render(*whole, f.tp, scene, kSize);
  ASSERT_TRUE(publish(*whole, f.labels, f.lookup, false, 0, false).ok());
  const auto labelled = render(*whole, f.tp, scene, kSize);
  ASSERT_TRUE(unlabelled.ok() && labelled.ok());
  EXPECT_LT(fluocast::reference::compare_rgba8(unlabelled.value()->rgba, labelled.value()->rgba).psnr_db, 30.0);
}

// A 128x128x64 u16 channel (2 MiB) under a 1 MiB budget: bricked automatically, its 4 MiB of label
// IDs too; channel and label bricks together stay under the budget and the frame equals the whole one.
TEST(BrickedLabels, LabelledVolumeTwiceTheBudgetDrawsWithinIt) {
  render::RenderThreadOptions budgeted;
  budgeted.gpu_budget_mb = 1;
  auto thread = start(budgeted);
  auto whole = start({});
  ASSERT_TRUE(thread && whole);
  const Fixture f = make_fixture({128, 128, 64}, 6, 6, /*sixteen_bit=*/true);
  ASSERT_EQ(f.tp->channels[0]->byte_size(), std::size_t{2} << 20);
  ASSERT_TRUE(publish(*thread, f.labels, f.lookup, true, 0, false).ok());
  ASSERT_TRUE(publish(*whole, f.labels, f.lookup, false, 0, false).ok());
  core::Scene scene = render::make_default_scene(f.info, 1.0);
  scene.channels[0].low_threshold = 0.1f;
  for (const auto mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    scene.view.mode = mode;
    core::orbit(scene.view.camera, 0.3, 0.4);
    ++scene.revision;
    expect_close(render(*thread, f.tp, scene, 48), render(*whole, f.tp, scene, 48),
                 mode == core::RenderMode::kDvr ? "budget_dvr" : "budget_mip");
  }
  const auto s = thread->stats();
  std::printf("[bricked labels] budget: frames %llu uploads %llu evictions %llu peak %zu B (budget %d B)\n",
              static_cast<unsigned long long>(s.bricked_frames), static_cast<unsigned long long>(s.brick_uploads),
              static_cast<unsigned long long>(s.brick_evictions), s.brick_peak_bytes, 1 << 20);
  EXPECT_EQ(s.bricked_frames, 2u);
  EXPECT_LE(s.brick_peak_bytes, std::size_t{1} << 20);
  EXPECT_GT(s.brick_evictions, 0u);
  EXPECT_EQ(s.brick_over_budget, 0u);
  EXPECT_EQ(s.texture_bytes, 0u) << "no whole-volume texture";
  EXPECT_EQ(s.gl_errors, 0u);
}

// A channel "on disk" for the render thread: every read goes through read_box.
class StreamedSource final : public core::VoxelSource {
 public:
  explicit StreamedSource(std::shared_ptr<const core::Volume> v) : v_(std::move(v)) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    return v_->read_box(origin, size, out);
  }

 private:
  std::shared_ptr<const core::Volume> v_;
};

// A timepoint whose one channel is `channel` "on disk" (streamed through StreamedSource).
std::shared_ptr<core::Timepoint> streamed_timepoint(const std::shared_ptr<const core::Volume>& channel) {
  auto streamed = std::make_shared<core::Volume>(
      core::Volume::streamed(channel->dims(), channel->type(), channel->spacing_um(), std::make_shared<StreamedSource>(channel)));
  streamed->set_range(channel->min_value(), channel->max_value());
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(std::move(streamed));
  return tp;
}

struct LiveOutcome {
  core::Status status;
  std::shared_ptr<const LabelVolume> labels;  // expanded from the label bricks of a run in tiles
  bool in_tiles = false;
  std::size_t components = 0;
  std::size_t progress_reports = 0;
};

LiveOutcome run_brainbow(render::RenderThread& thread, const Fixture& f,
                         std::shared_ptr<core::Timepoint> timepoint = nullptr) {
  if (!timepoint) timepoint = f.tp;
  LiveJobRequest request;
  request.set_id = 1;
  request.dataset = core::Dataset::from_timepoints(f.info, {timepoint});
  request.loaded = timepoint;
  request.params.seed = 5;
  request.params.passes = reference::cell_scene_passes();
  auto outcome = std::make_shared<LiveOutcome>();
  LiveJobCallbacks callbacks;
  callbacks.on_progress = [outcome](const LiveProgress&) { ++outcome->progress_reports; };
  callbacks.on_finished = [outcome](LiveLabelResult result, std::size_t shown) {
    outcome->in_tiles = result.in_tiles;
    outcome->components = result.components[shown].count();
    if (result.sparse_labels) {
      LabelVolume ids(result.sparse_labels->dims(), glm::dvec3(1.0));
      result.sparse_labels->read_box({0, 0, 0}, ids.dims, ids.ids);
      outcome->labels = std::make_shared<const LabelVolume>(std::move(ids));
    } else {
      outcome->labels = std::make_shared<const LabelVolume>(std::move(result.labels[shown]));
    }
  };
  render::ComputeJob job = make_live_label_job(std::move(request), std::move(callbacks));
  outcome->status = run_compute(thread, std::move(job));
  return *outcome;
}

TEST(BrickedLabels, LiveBrainbowOnABrickedChannelDrawsLikeTheWholePath) {
  render::RenderThreadOptions bricked_options;
  bricked_options.brick_size = kBrick;
  auto bricked = start(bricked_options);
  auto whole = start({});
  ASSERT_TRUE(bricked && whole);
  const Fixture f = make_fixture({48, 40, 20}, 3, 3);
  const LiveOutcome b = run_brainbow(*bricked, f);
  const LiveOutcome w = run_brainbow(*whole, f);
  ASSERT_TRUE(b.status.ok()) << b.status.error().message;
  ASSERT_TRUE(w.status.ok()) << w.status.error().message;
  ASSERT_TRUE(b.labels && w.labels);
  EXPECT_EQ(b.labels->ids, w.labels->ids) << "the same seed gives the same labels";
  core::Scene scene = render::make_default_scene(f.info, 1.0);
  scene.channels[0].low_threshold = 0.1f;
  core::orbit(scene.view.camera, 0.4, 0.5);
  for (const auto mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    scene.view.mode = mode;
    ++scene.revision;
    expect_close(render(*bricked, f.tp, scene, 64), render(*whole, f.tp, scene, 64),
                 mode == core::RenderMode::kDvr ? "live_dvr" : "live_mip");
  }
  EXPECT_EQ(bricked->stats().texture_bytes, 0u) << "no whole-volume texture for the display";
}

std::unique_ptr<render::RenderThread> start_budgeted(std::size_t gpu_budget_mb) {
  render::RenderThreadOptions budgeted;
  budgeted.gpu_budget_mb = gpu_budget_mb;
  return start(budgeted);
}

// Issue #9 p5: whole label volumes over the budget → Brainbow tile by tile on the render thread
// (the largest tile core the budget grants: 32³, a 40³ box of 2.2 MiB of the 4 MiB compute jobs
// may hold); the IDs equal the CPU twin's with the same tiles (the GPU measure's rounding aside);
// the same channel streamed from disk (tiles read on a reader thread) gives the same IDs.
TEST(BrickedLabels, BrainbowOverTheBudgetRunsInTilesLikeTheCpuTwin) {
  auto thread = start_budgeted(8);
  ASSERT_TRUE(thread);
  const Fixture f = make_fixture({96, 96, 32}, 8, 8, /*sixteen_bit=*/true);
  const LiveOutcome gpu = run_brainbow(*thread, f);
  ASSERT_TRUE(gpu.status.ok()) << gpu.status.error().message;
  ASSERT_TRUE(gpu.in_tiles && gpu.labels);
  EXPECT_GT(gpu.progress_reports, 9u) << "progress between slices";

  BrainbowParams params;
  params.seed = 5;
  params.passes = reference::cell_scene_passes();
  TiledBrainbowOptions options;
  options.tile_core = 32;
  auto cpu = tiled_brainbow_cpu(f.tp->channels[0], params, options);
  ASSERT_TRUE(cpu.ok()) << cpu.error().message;
  LabelVolume cpu_ids(cpu->labels->dims(), glm::dvec3(1.0));
  cpu->labels->read_box({0, 0, 0}, cpu_ids.dims, cpu_ids.ids);
  std::size_t same = 0;
  for (std::size_t i = 0; i < cpu_ids.ids.size(); ++i) same += cpu_ids.ids[i] == gpu.labels->ids[i] ? 1 : 0;
  const double agreement = double(same) / double(cpu_ids.ids.size());
  std::printf("[bricked labels] tiled GPU vs CPU twin: %zu vs %zu components, %.5f of voxels equal\n", gpu.components,
              cpu->table.count(), agreement);
  EXPECT_GE(agreement, 0.999);
  EXPECT_NEAR(double(gpu.components), double(cpu->table.count()), 0.01 * double(cpu->table.count()) + 1.0);

  // Streamed from disk: the same tiles, read off the render thread.
  const auto streamed_tp = streamed_timepoint(f.tp->channels[0]);
  const LiveOutcome streamed = run_brainbow(*thread, f, streamed_tp);
  ASSERT_TRUE(streamed.status.ok()) << streamed.status.error().message;
  ASSERT_TRUE(streamed.in_tiles && streamed.labels);
  EXPECT_EQ(streamed.labels->ids, gpu.labels->ids);

  // Drawn within the budget, the job's reservation released.
  core::Scene scene = render::make_default_scene(f.info, 1.0);
  const auto frame = render(*thread, streamed_tp, scene, 48);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_LE(thread->stats().brick_peak_bytes, std::size_t{8} << 20);
  EXPECT_EQ(thread->stats().gl_errors, 0u);
}

TEST(BrickedLabels, BrainbowOverTheBudgetIsRefusedClearly) {
  auto thread = start_budgeted(1);
  ASSERT_TRUE(thread);
  const Fixture f = make_fixture({128, 128, 64}, 6, 6, /*sixteen_bit=*/true);
  const LiveOutcome outcome = run_brainbow(*thread, f);
  ASSERT_FALSE(outcome.status.ok());
  EXPECT_EQ(outcome.status.error().code, core::ErrorCode::kResourceExhausted);
  const std::string& message = outcome.status.error().message;
  std::printf("[bricked labels] refusal: %s\n", message.c_str());
  EXPECT_NE(message.find("in tiles of 32³"), std::string::npos) << message;
  EXPECT_NE(message.find("MiB"), std::string::npos) << message;
  EXPECT_EQ(outcome.labels, nullptr);
  // The reservation ended with the job: frames get the whole budget again.
  core::Scene scene = render::make_default_scene(f.info, 1.0);
  const auto frame = render(*thread, f.tp, scene, 32);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_LE(thread->stats().brick_peak_bytes, std::size_t{1} << 20);
}


std::vector<std::uint32_t> expanded_ids(const render::HostLabelIds& ids) {
  const glm::ivec3 d = ids.dims();
  std::vector<std::uint32_t> out(static_cast<std::size_t>(d.x) * d.y * d.z);
  ids.read_box({0, 0, 0}, d, out);
  return out;
}

// Issue #9 p5: tracking that cannot hold whole label volumes labels every timepoint by Synthetic
// Brainbow in a render-thread job (render_thread_labeller, awaited here as on the session's
// off-strand thread). Over the budget (8 MiB: 32³ tile cores, as above) each timepoint of touching
// cells is labelled tile by tile and its IDs equal the CPU twin's (tiled_brainbow_labeller, same
// seed and tiles) voxel for voxel, and so do the tracks; progress comes between slices. Cancelling
// mid-run returns at once, the job ends at its next slice and the budget is free again. Without a
// budget a timepoint is labelled whole (the whole CPU run's IDs); a budget without room for a 32³
// tile is refused clearly.
TEST(BrickedLabels, TrackingLabelsEveryTimepointInTilesLikeTheCpuTwin) {
  auto thread = start_budgeted(8);
  ASSERT_TRUE(thread);
  // 80×80×24 of u8 cells: 5.3 MiB of whole label volumes and 4.3 MiB for a 64³ core's box, over
  // the 4 MiB compute jobs may hold.
  auto scene = reference::make_touching_cells({80, 80, 24}, 6, 6, 1, 11);
  std::vector<std::shared_ptr<const core::Volume>> channels;
  for (int t = 0; t < 3; ++t) {
    channels.push_back(std::make_shared<const core::Volume>(reference::render_cells(scene).volume));
    scene = reference::moved(scene, 2.0, 7 + t);
  }
  const ChannelAt channel_at = [&](int t) -> core::Result<std::shared_ptr<const core::Volume>> {
    return channels[static_cast<std::size_t>(t)];
  };
  BrainbowParams params;
  params.seed = 5;
  params.passes = tracking_passes();
  const ComputeSubmit submit = [&thread](render::ComputeJob job) { thread->submit_compute(kKey, std::move(job)); };
  const SparseLabeller gpu = render_thread_labeller(submit, params);
  TiledBrainbowOptions tiles;
  tiles.tile_core = 32;
  const SparseLabeller cpu = tiled_brainbow_labeller(params, tiles);

  std::vector<std::pair<int, double>> progress;
  SparseTrackingOptions options;
  options.progress = [&](int t, double f) {
    progress.emplace_back(t, f);
    return true;
  };
  auto on_gpu = track_sparse(channel_at, 0, 2, gpu, options);
  ASSERT_TRUE(on_gpu.ok()) << on_gpu.error().message;
  auto on_cpu = track_sparse(channel_at, 0, 2, cpu);
  ASSERT_TRUE(on_cpu.ok()) << on_cpu.error().message;
  ASSERT_EQ(on_gpu->timepoints.size(), 3u);
  for (std::size_t t = 0; t < 3; ++t) {
    SCOPED_TRACE("timepoint " + std::to_string(t));
    const glm::ivec3 dims = channels[t]->dims();
    const std::vector<std::uint32_t> g = expanded_ids(*on_gpu->timepoints[t].ids);
    const std::vector<std::uint32_t> c = expanded_ids(*on_cpu->timepoints[t].ids);
    ASSERT_EQ(g.size(), static_cast<std::size_t>(dims.x) * dims.y * dims.z);
    std::size_t same = 0;
    for (std::size_t i = 0; i < g.size(); ++i) same += g[i] == c[i] ? 1 : 0;
    std::printf("[bricked labels] tracked timepoint %zu: %zu components on the GPU, %zu on the CPU twin, %zu of %zu voxels equal\n",
                t, on_gpu->timepoints[t].table.count(), on_cpu->timepoints[t].table.count(), same, g.size());
    EXPECT_EQ(same, g.size()) << "tiled Brainbow on the render thread = its CPU twin";
    EXPECT_GT(on_gpu->timepoints[t].table.count(), 24u) << "36 touching cells, not one thresholded blob";
  }
  EXPECT_EQ(tracks_csv(on_gpu->points), tracks_csv(on_cpu->points));
  EXPECT_EQ(track_events_csv(on_gpu->events), track_events_csv(on_cpu->events));
  std::size_t distinct = 0;
  for (std::size_t i = 1; i < progress.size(); ++i) distinct += progress[i].second > progress[i - 1].second ? 1 : 0;
  EXPECT_GT(distinct, 9u) << "progress within each timepoint, between slices";

  // Cancel in the middle of timepoint 1.
  SparseTrackingOptions cancelling;
  std::optional<std::chrono::steady_clock::time_point> asked;
  cancelling.progress = [&asked](int t, double f) {
    if (t < 1 || f < 0.45) return true;
    if (!asked) asked = std::chrono::steady_clock::now();
    return false;
  };
  auto cancelled = track_sparse(channel_at, 0, 2, gpu, cancelling);
  ASSERT_FALSE(cancelled.ok());
  EXPECT_EQ(cancelled.error().code, core::ErrorCode::kCancelled);
  ASSERT_TRUE(asked.has_value());
  const auto returned = std::chrono::steady_clock::now();
  // The key's next job runs once the cancelled one has ended (a key's jobs run in order).
  render::ComputeJob after;
  after.slice = [](render::ComputeContext&) -> core::Result<bool> { return true; };
  ASSERT_TRUE(run_compute(*thread, std::move(after)).ok());
  const auto ms = [&](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(t - *asked).count();
  };
  std::printf("[bricked labels] cancel: the labeller returned after %.1f ms, the job had ended after %.1f ms\n",
              ms(returned), ms(std::chrono::steady_clock::now()));
  core::DatasetInfo info;
  info.dims = channels[0]->dims();
  info.channel_count = 1;
  info.timepoint_count = 1;
  info.type = channels[0]->type();
  info.voxel_size_um = channels[0]->spacing_um();
  info.channels.resize(1);
  auto tp = std::make_shared<core::Timepoint>();
  tp->channels.push_back(channels[0]);
  const auto frame = render(*thread, tp, render::make_default_scene(info, 1.0), 32);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_LE(thread->stats().brick_peak_bytes, std::size_t{8} << 20);
  EXPECT_EQ(thread->stats().gl_errors, 0u);

  // Without a budget an in-memory timepoint is labelled whole, as RunBrainbow's whole run: the IDs
  // of the whole-volume CPU engine (compacted).
  auto unbudgeted = start({});
  ASSERT_TRUE(unbudgeted);
  const ComputeSubmit whole_submit = [&unbudgeted](render::ComputeJob job) {
    unbudgeted->submit_compute(kKey, std::move(job));
  };
  auto whole = render_thread_labeller(whole_submit, params)(channels[0], {});
  ASSERT_TRUE(whole.ok()) << whole.error().message;
  EXPECT_FALSE(whole->ids->sparse()) << "the whole run's IDs, shared";
  auto cpu_whole = run_brainbow_cpu(*channels[0], params);
  ASSERT_TRUE(cpu_whole.ok());
  EXPECT_EQ(expanded_ids(*whole->ids), compact_ids(*cpu_whole).ids);
  EXPECT_EQ(whole->table.count(), analyze_components(compact_ids(*cpu_whole))->count());

  // No room for a 32³ tile: a clear refusal.
  auto tight = start_budgeted(1);
  ASSERT_TRUE(tight);
  const ComputeSubmit tight_submit = [&tight](render::ComputeJob job) { tight->submit_compute(kKey, std::move(job)); };
  auto refused = track_sparse(channel_at, 0, 2, render_thread_labeller(tight_submit, params));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(refused.error().message.find("in tiles of 32³"), std::string::npos) << refused.error().message;
}

core::Status show_set(render::RenderThread& thread, std::uint64_t set_id, std::shared_ptr<const core::Timepoint> tp,
                      const SelectionComponents& c) {
  LabelSetUpload upload;
  upload.set_id = set_id;
  upload.channel = 0;
  upload.timepoint = std::move(tp);
  upload.dense = c.dense;
  upload.sparse = c.sparse;
  upload.lookup = c.lookup;
  return run_compute(thread, make_label_set_job(std::move(upload), {}));
}

// Issue #9 p5: RunSelectionComponents on a streamed channel keeps only the painted 32³ bricks'
// IDs (render::HostLabelIds, sparse). Drawn through render bricks of 16 (not aligned with the
// 32³ label bricks), they give exactly the frame of the same components held whole on the same
// streamed channel, and the whole path's labelled frame within the bricked tolerance.
TEST(BrickedLabels, SparseComponentsOfAStreamedChannelDrawLikeTheDenseOnes) {
  render::RenderThreadOptions bricked_options;
  bricked_options.brick_size = kBrick;
  auto sparse_thread = start(bricked_options);
  auto dense_thread = start(bricked_options);
  auto whole = start({});
  ASSERT_TRUE(sparse_thread && dense_thread && whole);
  const Fixture f = make_fixture({64, 48, 32}, 4, 3);
  // The selection: the labelled cells, without the voxels that touch another cell (so each cell is
  // its own component).
  const std::shared_ptr<const core::Volume> channel = f.tp->channels[0];
  core::Volume mask(channel->dims(), core::DataType::kU8, channel->spacing_um());
  const LabelVolume& truth = *f.labels;
  for (int z = 0; z < truth.dims.z; ++z)
    for (int y = 0; y < truth.dims.y; ++y)
      for (int x = 0; x < truth.dims.x; ++x) {
        const std::uint32_t id = truth.at(x, y, z);
        bool border = false;
        for (const glm::ivec3 o : {glm::ivec3(1, 0, 0), glm::ivec3(0, 1, 0), glm::ivec3(0, 0, 1), glm::ivec3(-1, 0, 0),
                                   glm::ivec3(0, -1, 0), glm::ivec3(0, 0, -1)}) {
          const glm::ivec3 n = glm::ivec3(x, y, z) + o;
          if (glm::any(glm::lessThan(n, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(n, truth.dims))) continue;
          const std::uint32_t other = truth.at(n.x, n.y, n.z);
          border = border || (other != 0 && other != id);
        }
        mask.as<std::uint8_t>()[mask.index(x, y, z)] = id != 0 && !border ? 255 : 0;
      }
  const auto streamed_tp = streamed_timepoint(channel);
  const std::shared_ptr<const core::Volume> streamed_channel = streamed_tp->channels[0];
  auto sparse_mask = segment::sparse_from_dense(mask, *streamed_channel);
  ASSERT_TRUE(sparse_mask.ok()) << sparse_mask.error().message;
  auto sparse = selection_components(*segment::sparse_mask_volume(*sparse_mask), streamed_channel.get());
  auto dense = selection_components(mask, channel.get());
  ASSERT_TRUE(sparse.ok() && dense.ok());
  ASSERT_TRUE(sparse->sparse && dense->dense);
  ASSERT_GE(dense->table.count(), 6u);
  ASSERT_EQ(sparse->table.count(), dense->table.count());

  ASSERT_TRUE(show_set(*sparse_thread, 1, streamed_tp, *sparse).ok());
  ASSERT_TRUE(show_set(*dense_thread, 1, streamed_tp, *dense).ok());
  ASSERT_TRUE(show_set(*whole, 1, f.tp, *dense).ok());
  core::Scene scene = render::make_default_scene(f.info, 1.0);
  scene.channels[0].low_threshold = 0.1f;
  const auto unlabelled_stats = sparse_thread->stats();
  for (const auto mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    scene.view.mode = mode;
    core::orbit(scene.view.camera, 0.4, 0.5);
    ++scene.revision;
    const char* name = mode == core::RenderMode::kDvr ? "sparse_dvr" : "sparse_mip";
    const auto from_sparse = render(*sparse_thread, streamed_tp, scene, 64);
    const auto from_dense = render(*dense_thread, streamed_tp, scene, 64);
    ASSERT_TRUE(from_sparse.ok() && from_dense.ok()) << name;
    const auto diff = fluocast::reference::compare_rgba8(from_sparse.value()->rgba, from_dense.value()->rgba);
    std::printf("[bricked labels] %s vs dense IDs: max_abs %.0f\n", name, diff.max_abs);
    EXPECT_EQ(diff.max_abs, 0.0) << name << ": the sparse IDs draw exactly like the dense ones";
    expect_close(from_sparse, render(*whole, f.tp, scene, 64), name);
  }
  const auto s = sparse_thread->stats();
  EXPECT_EQ(s.bricked_frames - unlabelled_stats.bricked_frames, 2u);
  EXPECT_EQ(s.texture_bytes, 0u) << "no whole-volume texture for a streamed channel";
  EXPECT_EQ(s.gl_errors, 0u);
  std::printf("[bricked labels] sparse IDs: %zu of %d label bricks, %zu B (dense %zu B)\n", sparse->sparse->brick_count(),
              2 * 2 * 1, sparse->sparse->host_bytes(), dense->dense->ids.size() * sizeof(std::uint32_t));

  // The labels change the picture (the comparison above is not of two unlabelled frames).
  const auto labelled = render(*sparse_thread, streamed_tp, scene, 64);
  render::ComputeJob hide = make_label_display_job(LabelDisplay{1, false, 0, false}, {});
  ASSERT_TRUE(run_compute(*sparse_thread, std::move(hide)).ok());
  ++scene.revision;
  const auto plain = render(*sparse_thread, streamed_tp, scene, 64);
  ASSERT_TRUE(labelled.ok() && plain.ok());
  EXPECT_LT(fluocast::reference::compare_rgba8(plain.value()->rgba, labelled.value()->rgba).psnr_db, 30.0);
}

// Issue #9 p5: a tracking set tracked sparsely (a streamed or over-budget channel) follows the time
// slider through the sparse timepoint job: a timepoint's renamed sparse IDs draw exactly like the
// dense Tracker's renamed volume of that timepoint shown by the dense timepoint job, drawn in
// bricks (host IDs) and whole (a texture expanded from the sparse IDs).
TEST(BrickedLabels, SparselyTrackedTimepointsDrawLikeTheDenseOnes) {
  const glm::ivec3 dims{64, 48, 32};
  std::vector<std::shared_ptr<core::Timepoint>> timepoints;
  std::vector<LabelVolume> components;
  for (int t = 0; t < 2; ++t) {
    auto volume = std::make_shared<core::Volume>(reference::event_series_timepoint(dims, t));
    auto mask = threshold_mask(*volume, 0.1f);
    ASSERT_TRUE(mask.ok());
    auto labelled = connected_components(*mask, Connectivity::k26);
    ASSERT_TRUE(labelled.ok());
    components.push_back(std::move(*labelled));
    timepoints.push_back(std::make_shared<core::Timepoint>());
    timepoints.back()->channels.push_back(std::move(volume));
  }
  auto dense = track_labels(components);
  ASSERT_TRUE(dense.ok());
  auto tracked = track_sparse([&](int t) -> core::Result<std::shared_ptr<const core::Volume>> {
    return timepoints[static_cast<std::size_t>(t)]->channels[0];
  }, 0, 1, reference::threshold_labeller(0.1f));
  ASSERT_TRUE(tracked.ok()) << tracked.error().message;
  auto sparse = live_sparse_tracking(std::move(*tracked), 3);
  ASSERT_TRUE(sparse.ok());
  core::DatasetInfo info;
  info.dims = dims;
  info.channel_count = 1;
  info.timepoint_count = 2;
  info.type = core::DataType::kU8;
  info.voxel_size_um = timepoints[0]->channels[0]->spacing_um();
  info.channels.resize(1);
  core::Scene scene = render::make_default_scene(info, 1.0);
  scene.channels[0].low_threshold = 0.1f;
  core::orbit(scene.view.camera, 0.4, 0.5);
  const LabelDisplay display{1, true, 0, false};
  for (const int brick : {kBrick, 0}) {
    SCOPED_TRACE(brick > 0 ? "in bricks" : "whole");
    render::RenderThreadOptions options;
    options.brick_size = brick;
    auto sparse_thread = start(options);
    auto dense_thread = start(options);
    ASSERT_TRUE(sparse_thread && dense_thread);
    // Both sets start at timepoint 0, then the slider moves to 1.
    LabelSetUpload upload;
    upload.set_id = 1;
    upload.timepoint = timepoints[0];
    upload.lookup = sparse->lookup;
    upload.sparse = sparse->sparse_series[0];
    ASSERT_TRUE(run_compute(*sparse_thread, make_label_set_job(upload, {})).ok());
    upload.sparse = nullptr;
    upload.dense = std::make_shared<const LabelVolume>(dense->labels[0]);
    ASSERT_TRUE(run_compute(*dense_thread, make_label_set_job(upload, {})).ok());
    ++scene.revision;
    const auto before = render(*sparse_thread, timepoints[1], scene, 64);
    ASSERT_TRUE(run_compute(*sparse_thread, make_sparse_label_timepoint_job(display, sparse->sparse_series[1], sparse->lookup, {})).ok());
    ASSERT_TRUE(run_compute(*dense_thread, make_label_timepoint_job(display, std::make_shared<const LabelVolume>(dense->labels[1]),
                                                                    sparse->lookup, {}))
                    .ok());
    ++scene.revision;
    const auto from_sparse = render(*sparse_thread, timepoints[1], scene, 64);
    const auto from_dense = render(*dense_thread, timepoints[1], scene, 64);
    ASSERT_TRUE(before.ok() && from_sparse.ok() && from_dense.ok());
    EXPECT_EQ(fluocast::reference::compare_rgba8(from_sparse.value()->rgba, from_dense.value()->rgba).max_abs, 0.0)
        << "the sparse timepoint draws exactly like the dense one";
    EXPECT_GT(fluocast::reference::compare_rgba8(before.value()->rgba, from_sparse.value()->rgba).max_abs, 0.0)
        << "the job switched the shown labels to timepoint 1";
    // Outside the set's range (no IDs) the set is hidden.
    ASSERT_TRUE(run_compute(*sparse_thread, make_sparse_label_timepoint_job(display, nullptr, sparse->lookup, {})).ok());
    ASSERT_TRUE(run_compute(*dense_thread, make_label_display_job(LabelDisplay{1, false, 0, false}, {})).ok());
    ++scene.revision;
    const auto hidden = render(*sparse_thread, timepoints[1], scene, 64);
    const auto plain = render(*dense_thread, timepoints[1], scene, 64);
    ASSERT_TRUE(hidden.ok() && plain.ok());
    EXPECT_EQ(fluocast::reference::compare_rgba8(hidden.value()->rgba, plain.value()->rgba).max_abs, 0.0);
    EXPECT_EQ(sparse_thread->stats().gl_errors, 0u);
  }
}

}  // namespace
}  // namespace fluocast::label
