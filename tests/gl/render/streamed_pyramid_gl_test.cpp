// Streamed channels without a file pyramid (issue #9 p1, p2): the first frame of a mostly empty
// streamed volume reads and uploads only its occupied bricks (ranges from the open pass's grid),
// and interactive frames switch to a level built from the stream in the background (or, made by
// the open pass, use it from the first frame), showing the same image as the in-memory pyramid's level.
#include <chrono>
#include <cstdio>
#include <future>
#include <memory>
#include <thread>
#include <vector>

#include "gl_test_support.hpp"
#include "io/dataset_store.hpp"
#include "reference/render/reference_raycaster.hpp"
#include "render/default_scene.hpp"
#include "zarr_writer.hpp"

namespace fluocast::render {
namespace {

using testing::CapturedLog;
using testing::ImageResult;
using testing::render_sync;

// Two small blobs, each well inside one 32^3 brick, in an otherwise empty volume.
double two_blobs(const std::vector<std::int64_t>& i) {
  const auto blob = [&](double cx, double cy, double cz, double peak) {
    const double x = static_cast<double>(i[4]) - cx, y = static_cast<double>(i[3]) - cy, z = static_cast<double>(i[2]) - cz;
    return std::max(0.0, peak - 100.0 * (x * x + y * y + z * z));
  };
  return std::max(blob(48, 80, 16, 3000.0), blob(112, 16, 48, 2400.0));
}

io::test::ZarrSpec spec_of(std::int64_t z, std::int64_t y, std::int64_t x, double (*value)(const std::vector<std::int64_t>&)) {
  io::test::ZarrSpec spec;
  spec.shape = {1, 1, z, y, x};
  spec.chunks = {1, 1, 32, 32, 32};
  spec.compressor = "zstd";
  spec.value = value;
  return spec;
}

std::shared_ptr<const core::Timepoint> open_timepoint(io::DatasetStore& store, const std::filesystem::path& path,
                                                      core::DatasetInfo* info = nullptr) {
  auto dataset = store.open(path.string());
  if (!dataset) {
    ADD_FAILURE() << dataset.error().message;
    return nullptr;
  }
  if (info != nullptr) *info = dataset.value()->info();
  auto tp = dataset.value()->timepoint(0);
  if (!tp) {
    ADD_FAILURE() << tp.error().message;
    return nullptr;
  }
  return tp.value();
}

ImageResult render_interactive(RenderThread& thread, std::shared_ptr<const core::Timepoint> tp, const core::Scene& scene,
                               int size, std::uint64_t key) {
  auto promise = std::make_shared<std::promise<ImageResult>>();
  auto future = promise->get_future();
  RenderJob job;
  job.timepoint = std::move(tp);
  job.scene = scene;
  job.width = job.height = size;
  job.interactive = true;
  job.on_done = [promise](ImageResult r) { promise->set_value(std::move(r)); };
  thread.submit(key, std::move(job));
  if (future.wait_for(std::chrono::seconds(60)) != std::future_status::ready) {
    return core::make_error(core::ErrorCode::kInternal, "render timed out");
  }
  return future.get();
}

// Interactive frames (the camera turning a little each time) until one shows a coarser level.
ImageResult until_coarse(RenderThread& thread, const std::shared_ptr<const core::Timepoint>& tp, core::Scene& scene, int size,
                         std::uint64_t key, int& frames) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    ++scene.revision;
    auto image = render_interactive(thread, tp, scene, size, key);
    ++frames;
    if (!image || image.value()->level > 0) return image;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return core::make_error(core::ErrorCode::kInternal, "no coarser level within 20 s");
}

TEST(StreamedRanges, TheFirstFrameReadsAndUploadsOnlyTheOccupiedBricks) {
  io::test::TempDir dir;
  io::test::write_ome_zarr(dir / "sparse.ome.zarr", spec_of(64, 128, 128, two_blobs), 1, {1.0, 1.0, 1.0});  // 2 MiB
  RenderThreadOptions options;
  options.gpu_budget_mb = 1;
  options.host_brick_cache_mb = 1;
  options.brick_size = 32;  // 4 x 4 x 2 bricks
  options.multiresolution = false;
  auto log = std::make_shared<CapturedLog>();
  auto thread = testing::start_thread(log, options);
  ASSERT_NE(thread, nullptr);

  io::StoreOptions small;
  small.cache_bytes = std::size_t{1} << 20;  // under the 2 MiB timepoint: streamed
  small.recycle_bytes = 0;
  io::DatasetStore store(small);
  core::DatasetInfo info;
  auto tp = open_timepoint(store, dir / "sparse.ome.zarr", &info);
  ASSERT_NE(tp, nullptr);
  ASSERT_TRUE(tp->channels.front()->is_streamed());
  core::Scene scene = make_default_scene(info, 1.0);
  core::orbit(scene.view.camera, 0.4, 0.3);
  scene.channels[0].low_threshold = 0.05f;  // empty bricks are transparent

  const RenderStats before = thread->stats();
  auto streamed = render_sync(*thread, tp, scene, 64, 64);
  ASSERT_TRUE(streamed.ok()) << streamed.error().message;
  const RenderStats first = thread->stats();
  EXPECT_EQ(first.host_brick_reads - before.host_brick_reads, 2u) << "only the two occupied bricks are read";
  EXPECT_EQ(first.brick_uploads - before.brick_uploads, 2u) << "and uploaded";
  EXPECT_EQ(first.bricks_culled - before.bricks_culled, 30u) << "the 30 empty ones are culled before any read";

  // The same file in memory, drawn by the same thread (bricked under the same GPU budget).
  io::StoreOptions large;
  large.cache_bytes = std::size_t{64} << 20;
  io::DatasetStore dense_store(large);
  auto dense_tp = open_timepoint(dense_store, dir / "sparse.ome.zarr");
  ASSERT_NE(dense_tp, nullptr);
  ASSERT_FALSE(dense_tp->channels.front()->is_streamed());
  auto in_memory = render_sync(*thread, dense_tp, scene, 64, 64, 2);
  ASSERT_TRUE(in_memory.ok()) << in_memory.error().message;
  const RenderStats dense_stats = thread->stats();
  EXPECT_EQ(dense_stats.brick_uploads - first.brick_uploads, 2u) << "the in-memory render uploads the same bricks";
  const auto diff = reference::compare_rgba8(streamed.value()->rgba, in_memory.value()->rgba);
  std::size_t lit = 0;
  for (std::size_t p = 0; p < 64 * 64; ++p) lit += testing::luminance(in_memory.value()->rgba, p) > 8.0 ? 1 : 0;
  EXPECT_GT(lit, 20u) << "the blobs are visible";
  EXPECT_EQ(diff.max_abs, 0.0) << "psnr " << diff.psnr_db;
}

// A smooth ramp with bumps: every level differs from its neighbours.
double ramp(const std::vector<std::int64_t>& i) {
  const double x = static_cast<double>(i[4]), y = static_cast<double>(i[3]), z = static_cast<double>(i[2]);
  return 200.0 + 10.0 * x + 7.0 * y + 5.0 * z + ((i[4] / 8 + i[3] / 8 + i[2] / 8) % 2 == 0 ? 600.0 : 0.0);
}

TEST(StreamedPyramid, InteractiveFramesUseALevelBuiltFromTheStream) {
  io::test::TempDir dir;
  io::test::write_ome_zarr(dir / "ramp.ome.zarr", spec_of(128, 128, 128, ramp), 1, {1.0, 1.0, 1.0});  // 4 MiB
  RenderThreadOptions options;
  options.gpu_budget_mb = 2;
  options.host_brick_cache_mb = 1;  // streamed levels kept within 512 KiB: level 1 (512 KiB) and coarser do not fit together
  options.brick_size = 32;
  options.multiresolution_min_voxels = 1;
  auto log = std::make_shared<CapturedLog>();
  auto thread = testing::start_thread(log, options);
  ASSERT_NE(thread, nullptr);

  io::StoreOptions small;
  small.cache_bytes = std::size_t{2} << 20;
  small.recycle_bytes = 0;
  small.open.streamed_levels_bytes = 0;  // no levels from the open pass: the builder reads the stream
  io::DatasetStore store(small);
  core::DatasetInfo info;
  auto tp = open_timepoint(store, dir / "ramp.ome.zarr", &info);
  ASSERT_NE(tp, nullptr);
  ASSERT_TRUE(tp->channels.front()->is_streamed());
  ASSERT_TRUE(tp->levels.empty()) << "no file levels: the pyramid is built from the stream";
  core::Scene scene = make_default_scene(info, 1.0);
  core::orbit(scene.view.camera, 0.3, 0.2);
  const int size = 24;  // a pixel covers several voxels: the footprint wants a coarse level

  int frames = 0;
  const auto start = std::chrono::steady_clock::now();
  auto coarse = until_coarse(*thread, tp, scene, size, 1, frames);
  ASSERT_TRUE(coarse.ok()) << coarse.error().message;
  const double ready_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const int level = coarse.value()->level;
  EXPECT_GE(level, 2) << "level 1 is over the bound and never drawn";
  std::printf("[streamed pyramid] level %d after %d frames, %.0f ms\n", level, frames, ready_ms);

  // The same file in memory: its own pyramid (built from memory) at the same level, same image.
  io::StoreOptions large;
  large.cache_bytes = std::size_t{64} << 20;
  io::DatasetStore dense_store(large);
  auto dense_tp = open_timepoint(dense_store, dir / "ramp.ome.zarr");
  ASSERT_NE(dense_tp, nullptr);
  int dense_frames = 0;
  core::Scene dense_scene = scene;
  auto dense = until_coarse(*thread, dense_tp, dense_scene, size, 2, dense_frames);
  ASSERT_TRUE(dense.ok()) << dense.error().message;
  // Both at the view the streamed frame had: render once more each now that both pyramids exist.
  auto streamed_again = render_interactive(*thread, tp, scene, size, 1);
  auto dense_again = render_interactive(*thread, dense_tp, scene, size, 2);
  ASSERT_TRUE(streamed_again.ok() && dense_again.ok());
  EXPECT_EQ(streamed_again.value()->level, level);
  EXPECT_EQ(dense_again.value()->level, level);
  const auto diff = reference::compare_rgba8(streamed_again.value()->rgba, dense_again.value()->rgba);
  EXPECT_EQ(diff.max_abs, 0.0) << "psnr " << diff.psnr_db;

  // The open pass makes the levels in its one read (the renderer's bound: half its host brick
  // cache): the very first interactive frame is already at the coarse level, with the same image.
  io::StoreOptions with_levels = small;
  with_levels.open.streamed_levels_bytes = (std::size_t{1} << 20) / 2;
  io::DatasetStore open_pass_store(with_levels);
  auto open_pass_tp = open_timepoint(open_pass_store, dir / "ramp.ome.zarr");
  ASSERT_NE(open_pass_tp, nullptr);
  ASSERT_TRUE(open_pass_tp->channels.front()->is_streamed());
  ASSERT_EQ(open_pass_tp->levels.size(), 2u) << "levels 1 (not kept: over the bound) and 2";
  EXPECT_TRUE(open_pass_tp->levels[0].empty());
  auto first_interactive = render_interactive(*thread, open_pass_tp, scene, size, 3);
  ASSERT_TRUE(first_interactive.ok()) << first_interactive.error().message;
  EXPECT_EQ(first_interactive.value()->level, level) << "no frame at level 0 first";
  const auto open_pass_diff = reference::compare_rgba8(first_interactive.value()->rgba, dense_again.value()->rgba);
  EXPECT_EQ(open_pass_diff.max_abs, 0.0) << "psnr " << open_pass_diff.psnr_db;
  EXPECT_EQ(thread->stats().gl_errors, 0u);
}

}  // namespace
}  // namespace fluocast::render
