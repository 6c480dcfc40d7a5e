// Out of core (issue #9 point 6, last item): playing an OME-Zarr time series several times larger
// than the host cache budget through the DatasetStore and a render thread with a GPU budget: the
// host cache never holds more than its budget, timepoints that left it are really freed (nothing
// keeps the whole series in RAM), the file's multiscale levels reach the renderer, and the GPU
// side stays within its budget (bricked, counters).
#include <algorithm>
#include <cstdio>
#include <future>
#include <string>
#include <memory>
#include <vector>

#include "gl_test_support.hpp"
#include "io/dataset_store.hpp"
#include "io/open_dataset.hpp"
#include "tiff_writer.hpp"
#include "zarr_writer.hpp"

namespace fluocast::render {
namespace {

using testing::CapturedLog;
using testing::render_sync;

TEST(LargeData, PlayingASeriesLargerThanTheHostBudgetStaysWithinBothBudgets) {
  io::test::TempDir dir;
  io::test::ZarrSpec spec;
  spec.shape = {12, 1, 40, 128, 128};  // 12 timepoints of 128x128x40 u16 = 1.25 MiB each
  spec.chunks = {1, 1, 20, 64, 64};
  spec.compressor = "blosc";
  spec.value = [](const std::vector<std::int64_t>& i) {
    const auto d = [](std::int64_t v, std::int64_t c) { return static_cast<double>((v - c) * (v - c)); };
    return std::max(0.0, 3000.0 - 4.0 * (d(i[4], 40 + 5 * i[0]) + d(i[3], 64) + 4.0 * d(i[2], 16)));
  };
  io::test::write_ome_zarr(dir / "series.ome.zarr", spec, 2, {1.0, 0.5, 0.5}, false);

  io::StoreOptions store_options;
  store_options.cache_bytes = std::size_t{3} << 20;  // 3 MiB (1.5625 MiB per timepoint with its level)
  store_options.recycle_bytes = 0;
  io::DatasetStore store(store_options);
  auto dataset = store.open((dir / "series.ome.zarr").string());
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  const core::DatasetInfo& info = dataset.value()->info();
  ASSERT_EQ(info.timepoint_count, 12);
  const std::uint64_t series_bytes = info.total_bytes();
  ASSERT_GT(series_bytes, 3 * store_options.cache_bytes);

  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions render_options;
  render_options.gpu_budget_mb = 1;  // one timepoint is 1.25 MiB: bricked under the budget
  auto thread = testing::start_thread(log, render_options);
  ASSERT_NE(thread, nullptr);
  core::Scene scene = make_default_scene(info, 1.0);
  scene.view.mode = core::RenderMode::kMip;
  std::vector<std::weak_ptr<const core::Timepoint>> played;
  for (int loop = 0; loop < 2; ++loop) {
    for (int t = 0; t < info.timepoint_count; ++t) {
      auto tp = dataset.value()->timepoint(t);
      ASSERT_TRUE(tp.ok()) << tp.error().message;
      dataset.value()->prefetch(t, 1, true);
      EXPECT_EQ(tp.value()->levels.size(), 1u) << "the file's level 1 travels with the timepoint";
      ++scene.revision;
      auto image = render_sync(*thread, tp.value(), scene, 40, 40);
      ASSERT_TRUE(image.ok()) << image.error().message;
      played.push_back(tp.value());
      const auto s = store.stats();
      EXPECT_LE(s.cached_bytes, store_options.cache_bytes) << "t " << t;
      const RenderStats r = thread->stats();
      EXPECT_LE(r.brick_bytes, std::size_t{1} << 20);
    }
  }
  // Everything the cache dropped is gone from memory: at most the cached timepoints (and the one
  // the renderer's last frame remembers) are alive.
  std::size_t alive = 0;
  for (const auto& w : played) alive += w.expired() ? 0 : 1;
  const auto s = store.stats();
  std::printf("[out-of-core] series %llu B, cache budget %zu B, cached %zu B (%zu timepoints), evictions %llu, alive %zu\n",
              static_cast<unsigned long long>(series_bytes), store_options.cache_bytes, s.cached_bytes,
              s.cached_timepoints, static_cast<unsigned long long>(s.evictions), alive);
  EXPECT_GT(s.evictions, 10u);
  EXPECT_LE(alive, s.cached_timepoints + 2);
  const RenderStats r = thread->stats();
  EXPECT_EQ(r.bricked_frames, 24u);
  EXPECT_LE(r.brick_peak_bytes, std::size_t{1} << 20);
  EXPECT_EQ(r.brick_over_budget, 0u);
  EXPECT_EQ(r.gl_errors, 0u);
}

// Pyramidal OME-TIFF (SubIFDs): the file's levels reach the renderer with the timepoint, so the
// very first interactive frame already draws a coarser level; the same file without SubIFDs
// draws full resolution first (its pyramid is still being built).
TEST(LargeData, PyramidalOmeTiffLevelsServeTheFirstInteractiveFrame) {
  io::test::TempDir dir;
  io::test::TiffSpec spec;
  spec.width = spec.height = 128;
  spec.pages = 16;
  spec.rows_per_strip = 32;
  spec.description =
      "<?xml version=\"1.0\"?><OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><Image ID=\"Image:0\">"
      "<Pixels ID=\"Pixels:0\" DimensionOrder=\"XYZCT\" Type=\"uint16\" SizeX=\"128\" SizeY=\"128\" SizeZ=\"16\" "
      "SizeC=\"1\" SizeT=\"1\" PhysicalSizeX=\"0.5\" PhysicalSizeY=\"0.5\" PhysicalSizeZ=\"1\">"
      "<Channel ID=\"Channel:0:0\" SamplesPerPixel=\"1\"/><TiffData/></Pixels></Image></OME>";
  const auto blob = [](double x, double y, double z) {
    return std::max(0.0, 3000.0 - 0.8 * ((x - 64) * (x - 64) + (y - 50) * (y - 50)) - 40.0 * (z - 8) * (z - 8));
  };
  spec.value = [blob](int page, int, int x, int y) { return blob(x, y, page); };
  spec.level_value = [blob](int page, int level, int x, int y) {
    const double f = static_cast<double>(1 << level);
    return blob((x + 0.5) * f - 0.5, (y + 0.5) * f - 0.5, page);
  };
  io::test::write_tiff(dir / "flat.ome.tif", spec);
  spec.sub_ifd_levels = 2;  // 64 x 64 and 32 x 32, 16 planes each
  io::test::write_tiff(dir / "pyramid.ome.tif", spec);

  auto log = std::make_shared<CapturedLog>();
  RenderThreadOptions options;
  options.multiresolution_min_voxels = 0;
  auto thread = testing::start_thread(log, options);
  ASSERT_NE(thread, nullptr);
  auto first_interactive_level = [&](const std::string& name, std::size_t expected_levels) {
    auto dataset = io::open_dataset((dir / name).string());
    EXPECT_TRUE(dataset.ok()) << dataset.error().message;
    if (!dataset.ok()) return -1;
    auto tp = dataset.value()->timepoint(0);
    EXPECT_TRUE(tp.ok());
    if (!tp.ok()) return -1;
    EXPECT_EQ(tp.value()->levels.size(), expected_levels) << name;
    core::Scene scene = make_default_scene(dataset.value()->info(), 1.0);
    core::orbit(scene.view.camera, 0.2, 0.3);
    auto promise = std::make_shared<std::promise<testing::ImageResult>>();
    auto future = promise->get_future();
    RenderJob job;
    job.timepoint = tp.value();
    job.scene = scene;
    job.width = job.height = 32;  // about 2.4 µm per pixel: level 2 (2 µm voxels in x and y) fits
    job.interactive = true;
    job.on_done = [promise](testing::ImageResult r) { promise->set_value(std::move(r)); };
    thread->submit(1, std::move(job));
    auto result = future.get();
    EXPECT_TRUE(result.ok()) << result.error().message;
    return result.ok() ? result.value()->level : -1;
  };
  EXPECT_EQ(first_interactive_level("pyramid.ome.tif", 2u), 2);
  EXPECT_EQ(first_interactive_level("flat.ome.tif", 0u), 0) << "no file levels: the first frame cannot be coarse";
  EXPECT_EQ(thread->stats().gl_errors, 0u);
}

}  // namespace
}  // namespace fluocast::render
