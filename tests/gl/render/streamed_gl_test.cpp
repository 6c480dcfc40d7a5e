// Streaming from disk (issue #9 point 3): an OME-Zarr timepoint larger than the host budget is
// opened as streamed channels (no voxels in memory), drawn in bricks read chunk by chunk into a
// host LRU under its budget, and the image equals the in-memory render of the same file; a
// series of such timepoints plays within the budgets; a chunk that breaks while streaming is a
// clear error and the render thread keeps working; paths that need the whole channel refuse it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/histogram.hpp"
#include "core/streamed_volume.hpp"
#include "core/value_range_grid.hpp"
#include "gl_test_support.hpp"
#include "io/dataset_store.hpp"
#include "reference/render/reference_raycaster.hpp"
#include "tiff_writer.hpp"
#include "render/probe.hpp"
#include "zarr_writer.hpp"

namespace fluocast::render {
namespace {

using testing::CapturedLog;
using testing::render_sync;

// Resident set size of this process in bytes (Linux), 0 when unknown.
std::size_t rss_bytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return static_cast<std::size_t>(std::stoull(line.substr(6))) * 1024;
  }
  return 0;
}

// Two blobs in an otherwise empty volume, so many bricks are empty (culled once their range is known).
double blobs(const std::vector<std::int64_t>& i) {
  const auto d2 = [&](double cx, double cy, double cz) {
    const double x = static_cast<double>(i[4]) - cx, y = static_cast<double>(i[3]) - cy, z = static_cast<double>(i[2]) - cz;
    return x * x + y * y + 4.0 * z * z;
  };
  const double shift = 6.0 * static_cast<double>(i[0]);
  return std::max({0.0, 3000.0 - 2.0 * d2(60 + shift, 70, 30), 2500.0 - 3.0 * d2(130, 120 - shift, 50)});
}

io::test::ZarrSpec blob_spec(std::int64_t timepoints, std::int64_t z, std::int64_t y, std::int64_t x) {
  io::test::ZarrSpec spec;
  spec.shape = {timepoints, 1, z, y, x};
  spec.chunks = {1, 1, 32, 64, 64};
  spec.compressor = "zstd";
  spec.value = blobs;
  return spec;
}

RenderThreadOptions budgeted_options() {
  RenderThreadOptions options;
  options.gpu_budget_mb = 1;
  options.host_brick_cache_mb = 1;
  options.brick_size = 32;  // 36^3 u16 bricks of 91 KiB: about 11 fit each budget
  options.multiresolution = false;
  return options;
}

// A file opened through a DatasetStore whose cache is `cache_bytes` (a timepoint larger than
// that is streamed), with its first timepoint.
struct Opened {
  std::unique_ptr<io::DatasetStore> store;
  std::shared_ptr<io::StoredDataset> dataset;
  std::shared_ptr<const core::Timepoint> tp;
  const core::DatasetInfo& info() const { return dataset->info(); }
};

::testing::AssertionResult open_through_store(const std::filesystem::path& path, std::size_t cache_bytes, Opened& out,
                                              bool want_streamed = true) {
  io::StoreOptions options;
  options.cache_bytes = cache_bytes;
  options.recycle_bytes = 0;
  out.store = std::make_unique<io::DatasetStore>(options);
  auto dataset = out.store->open(path.string());
  if (!dataset) return ::testing::AssertionFailure() << dataset.error().message;
  out.dataset = dataset.value();
  auto tp = out.dataset->timepoint(0);
  if (!tp) return ::testing::AssertionFailure() << tp.error().message;
  out.tp = tp.value();
  if (out.tp->channels.front()->is_streamed() != want_streamed) {
    return ::testing::AssertionFailure() << (want_streamed ? "not streamed" : "streamed");
  }
  return ::testing::AssertionSuccess();
}

// The 128x128x80 u16 blob volume (2.5 MiB) as OME-Zarr, opened under a 2 MiB cache: streamed.
::testing::AssertionResult open_small_streamed_zarr(const io::test::TempDir& dir, Opened& out) {
  io::test::write_ome_zarr(dir / "big.ome.zarr", blob_spec(1, 80, 128, 128), 1, {1.0, 0.5, 0.5});
  return open_through_store(dir / "big.ome.zarr", std::size_t{2} << 20, out);
}

TEST(Streamed, ATimepointOverTheHostBudgetRendersBrickedEqualToTheInMemoryRender) {
  io::test::TempDir dir;
  io::test::write_ome_zarr(dir / "big.ome.zarr", blob_spec(1, 192, 256, 256), 1, {1.0, 0.5, 0.5});  // 24 MiB
  auto log = std::make_shared<CapturedLog>();
  auto thread = testing::start_thread(log, budgeted_options());
  ASSERT_NE(thread, nullptr);

  // Warm-up on a small in-memory volume: shaders and GL buffers are allocated before measuring,
  // the one-channel variant the streamed frames use included (its transfer function below).
  auto demo = testing::small_demo();
  core::Scene demo_scene = make_default_scene(demo->info(), 1.0);
  ASSERT_TRUE(render_sync(*thread, demo->timepoint(0).value(), demo_scene, 64, 64).ok());
  core::DatasetInfo one_channel;
  one_channel.dims = {256, 256, 192};
  one_channel.type = core::DataType::kU16;
  one_channel.channel_count = 1;
  one_channel.channels.resize(1);
  demo_scene.channels[0] = make_default_scene(one_channel, 1.0).channels[0];
  demo_scene.channels[0].low_threshold = 0.05f;
  for (std::size_t c = 1; c < demo_scene.channels.size(); ++c) demo_scene.channels[c].visible = false;
  ++demo_scene.revision;
  ASSERT_TRUE(render_sync(*thread, demo->timepoint(0).value(), demo_scene, 64, 64).ok());
  const RenderStats warm = thread->stats();
  const std::size_t rss_before = rss_bytes();

  io::StoreOptions small;
  small.cache_bytes = std::size_t{4} << 20;  // streams timepoints over 4 MiB
  small.recycle_bytes = 0;
  io::DatasetStore store(small);
  auto dataset = store.open((dir / "big.ome.zarr").string());
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  const core::DatasetInfo& info = dataset.value()->info();
  const std::uint64_t timepoint_bytes = info.bytes_per_timepoint();
  ASSERT_GT(timepoint_bytes, small.cache_bytes);
  auto tp = dataset.value()->timepoint(0);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  const core::Volume& channel = *tp.value()->channels.front();
  ASSERT_TRUE(channel.is_streamed());
  EXPECT_EQ(channel.byte_size(), 0u);
  EXPECT_EQ(channel.max_value(), 3000.0) << "range from the streaming pass at open";
  EXPECT_EQ(info.significant_bits, 12);

  core::Scene scene = make_default_scene(info, 1.0);
  core::orbit(scene.view.camera, 0.4, 0.3);
  scene.channels[0].low_threshold = 0.05f;  // empty bricks are transparent (culled once known)
  auto streamed = render_sync(*thread, tp.value(), scene, 64, 64);
  ASSERT_TRUE(streamed.ok()) << streamed.error().message;
  const RenderStats first = thread->stats();
  const std::size_t rss_first = rss_bytes();
  core::Scene turned = scene;
  core::orbit(turned.view.camera, 0.05, 0.0);
  ++turned.revision;
  auto again = render_sync(*thread, tp.value(), turned, 64, 64);
  ASSERT_TRUE(again.ok()) << again.error().message;
  const RenderStats second = thread->stats();
  const std::size_t rss_after = rss_bytes();
  EXPECT_GT(first.host_brick_reads, 0u);
  EXPECT_LE(second.host_brick_peak_bytes, std::size_t{1} << 20) << "host bricks never above their budget";
  EXPECT_LE(second.brick_peak_bytes, std::size_t{1} << 20);
  EXPECT_EQ(second.host_brick_read_errors, 0u);
  // The first frame culls by the open pass's coarse grid; bricks read refine their ranges, so the
  // second frame culls at least as many and uploads fewer (the first frame's are resident).
  EXPECT_GT(first.bricks_culled - warm.bricks_culled, 0u) << "empty bricks culled before any read";
  EXPECT_GE(second.bricks_culled - first.bricks_culled, first.bricks_culled - warm.bricks_culled);
  EXPECT_LT(second.brick_uploads - first.brick_uploads, first.brick_uploads - warm.brick_uploads);
  EXPECT_LE(store.stats().cached_bytes, small.cache_bytes);

  // The same file in memory (a store large enough not to stream), drawn by the same thread.
  io::StoreOptions large;
  large.cache_bytes = std::size_t{64} << 20;
  io::DatasetStore dense_store(large);
  auto dense = dense_store.open((dir / "big.ome.zarr").string());
  ASSERT_TRUE(dense.ok()) << dense.error().message;
  auto dense_tp = dense.value()->timepoint(0);
  ASSERT_TRUE(dense_tp.ok());
  ASSERT_FALSE(dense_tp.value()->channels.front()->is_streamed());
  auto in_memory = render_sync(*thread, dense_tp.value(), scene, 64, 64, 2);
  ASSERT_TRUE(in_memory.ok()) << in_memory.error().message;
  const auto diff = reference::compare_rgba8(streamed.value()->rgba, in_memory.value()->rgba);
  std::size_t lit = 0;
  for (std::size_t p = 0; p < 64 * 64; ++p) lit += testing::luminance(in_memory.value()->rgba, p) > 8.0 ? 1 : 0;
  const long long growth = static_cast<long long>(rss_after) - static_cast<long long>(rss_before);
  std::printf("[streamed] timepoint %llu B, host budget %zu B; psnr %.1f dB max_abs %.0f; lit %zu px; host bricks peak "
              "%zu B (%llu reads), GPU bricks peak %zu B; RSS growth %lld B (%lld B after the first frame)\n",
              static_cast<unsigned long long>(timepoint_bytes), small.cache_bytes, diff.psnr_db, diff.max_abs, lit,
              second.host_brick_peak_bytes, static_cast<unsigned long long>(second.host_brick_reads),
              second.brick_peak_bytes, growth, static_cast<long long>(rss_first) - static_cast<long long>(rss_before));
  EXPECT_GT(lit, 100u) << "the blobs are visible";
  EXPECT_GE(diff.psnr_db, 40.0);
  // Streaming holds the budgets plus the brick caches, never the timepoint (24 MiB) nor its texture:
  // the growth stays about the same (9-10 MB on llvmpipe, driver memory included) at 12 or 24 MiB.
  EXPECT_LT(growth, static_cast<long long>(timepoint_bytes / 2));

  // Histograms stream too: the same counts as the in-memory channel.
  const core::ChannelHistogram h_streamed = core::compute_histogram(channel);
  const core::ChannelHistogram h_dense = core::compute_histogram(*dense_tp.value()->channels.front());
  EXPECT_EQ(h_streamed.counts, h_dense.counts);
  EXPECT_EQ(h_streamed.voxels, h_dense.voxels);
  EXPECT_GT(h_streamed.counts[0], 0u);
}

TEST(Streamed, PlayingASeriesOfStreamedTimepointsStaysWithinTheBudgets) {
  io::test::TempDir dir;
  io::test::write_ome_zarr(dir / "series.ome.zarr", blob_spec(4, 80, 128, 128), 1, {1.0, 0.5, 0.5});  // 2.5 MiB each
  io::StoreOptions options;
  options.cache_bytes = std::size_t{2} << 20;
  options.recycle_bytes = 0;
  io::DatasetStore store(options);
  auto dataset = store.open((dir / "series.ome.zarr").string());
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  const core::DatasetInfo& info = dataset.value()->info();
  ASSERT_GT(info.bytes_per_timepoint(), options.cache_bytes) << "every timepoint alone is over the host budget";

  auto log = std::make_shared<CapturedLog>();
  auto thread = testing::start_thread(log, budgeted_options());
  ASSERT_NE(thread, nullptr);
  core::Scene scene = make_default_scene(info, 1.0);
  scene.view.mode = core::RenderMode::kMip;
  double previous_mean = -1.0;
  int changed = 0;
  for (int loop = 0; loop < 2; ++loop) {
    for (int t = 0; t < info.timepoint_count; ++t) {
      auto tp = dataset.value()->timepoint(t);
      ASSERT_TRUE(tp.ok()) << tp.error().message;
      ASSERT_TRUE(tp.value()->channels.front()->is_streamed());
      ++scene.revision;
      auto image = render_sync(*thread, tp.value(), scene, 40, 40);
      ASSERT_TRUE(image.ok()) << image.error().message;
      double mean = 0.0;
      for (std::size_t p = 0; p < 40 * 40; ++p) mean += testing::luminance(image.value()->rgba, p);
      if (previous_mean >= 0.0 && std::abs(mean - previous_mean) > 1.0) ++changed;
      previous_mean = mean;
      EXPECT_LE(store.stats().cached_bytes, options.cache_bytes);
      const RenderStats r = thread->stats();
      EXPECT_LE(r.host_brick_bytes, std::size_t{1} << 20);
      EXPECT_LE(r.brick_bytes, std::size_t{1} << 20);
    }
  }
  const RenderStats r = thread->stats();
  std::printf("[streamed] series of %d x %llu B under a %zu B host budget: host bricks peak %zu B, GPU bricks peak %zu B, "
              "%llu brick reads\n",
              info.timepoint_count, static_cast<unsigned long long>(info.bytes_per_timepoint()), options.cache_bytes,
              r.host_brick_peak_bytes, r.brick_peak_bytes, static_cast<unsigned long long>(r.host_brick_reads));
  EXPECT_GE(changed, 4) << "each timepoint shows its own data";
  EXPECT_LE(r.host_brick_peak_bytes, std::size_t{1} << 20);
  EXPECT_LE(r.brick_peak_bytes, std::size_t{1} << 20);
  EXPECT_EQ(r.bricked_frames, 8u);
  EXPECT_EQ(r.gl_errors, 0u);
}

TEST(Streamed, ABrokenChunkWhileStreamingIsAClearErrorAndRenderingGoesOn) {
  io::test::TempDir dir;
  Opened opened;
  ASSERT_TRUE(open_small_streamed_zarr(dir, opened));
  const auto& tp = opened.tp;

  // Truncate a chunk holding part of the first blob after the open (its range pass succeeded).
  const std::filesystem::path chunk = dir / "big.ome.zarr" / "0" / "0.0.0.1.0";
  ASSERT_TRUE(std::filesystem::exists(chunk));
  std::filesystem::resize_file(chunk, std::filesystem::file_size(chunk) / 2);

  auto log = std::make_shared<CapturedLog>();
  auto thread = testing::start_thread(log, budgeted_options());
  ASSERT_NE(thread, nullptr);
  core::Scene scene = make_default_scene(opened.info(), 1.0);
  auto broken = render_sync(*thread, tp, scene, 48, 48);
  ASSERT_FALSE(broken.ok());
  std::printf("[streamed] broken chunk: %s\n", broken.error().message.c_str());
  EXPECT_NE(broken.error().message.find("streamed from disk"), std::string::npos) << broken.error().message;
  EXPECT_NE(broken.error().message.find("chunk 0.0.0.1.0"), std::string::npos) << broken.error().message;
  EXPECT_EQ(broken.error().message.find(dir.path().string()), std::string::npos) << "no paths in errors";
  EXPECT_GE(thread->stats().host_brick_read_errors, 1u);

  // The thread goes on: an in-memory volume renders, and the broken one fails cleanly again.
  auto demo = testing::small_demo();
  auto fine = render_sync(*thread, demo->timepoint(0).value(), make_default_scene(demo->info(), 1.0), 48, 48, 2);
  EXPECT_TRUE(fine.ok()) << fine.error().message;
  ++scene.revision;
  EXPECT_FALSE(render_sync(*thread, tp, scene, 48, 48).ok());

  // A broken chunk at open (the range pass reads every chunk) is refused with the same clarity.
  io::StoreOptions options;
  options.cache_bytes = std::size_t{2} << 20;
  io::DatasetStore second(options);
  auto reopened = second.open((dir / "big.ome.zarr").string());
  ASSERT_FALSE(reopened.ok());
  EXPECT_NE(reopened.error().message.find("chunk 0.0.0.1.0"), std::string::npos) << reopened.error().message;
  EXPECT_EQ(thread->stats().gl_errors, 0u);
}

// A multipage TIFF over the host budget streams plane by plane (any codec: here LZW strips).
TEST(Streamed, ATiffStackOverTheHostBudgetStreamsPlaneByPlane) {
  io::test::TempDir dir;
  io::test::TiffSpec spec;
  spec.width = spec.height = 128;
  spec.pages = 80;  // 128x128x80 u16 = 2.5 MiB
  spec.rows_per_strip = 16;
  spec.compression = COMPRESSION_LZW;
  spec.value = [](int page, int, int x, int y) { return blobs({0, 0, page, y, x}); };
  io::test::write_tiff(dir / "stack.tif", spec);
  io::StoreOptions small;
  small.cache_bytes = std::size_t{2} << 20;
  io::DatasetStore store(small);
  auto dataset = store.open((dir / "stack.tif").string());
  ASSERT_TRUE(dataset.ok()) << dataset.error().message;
  auto tp = dataset.value()->timepoint(0);
  ASSERT_TRUE(tp.ok()) << tp.error().message;
  ASSERT_TRUE(tp.value()->channels.front()->is_streamed());
  EXPECT_EQ(tp.value()->channels.front()->max_value(), 3000.0);
  Opened dense;
  ASSERT_TRUE(open_through_store(dir / "stack.tif", std::size_t{64} << 20, dense, /*want_streamed=*/false));
  const auto& dense_tp = dense.tp;

  auto log = std::make_shared<CapturedLog>();
  auto thread = testing::start_thread(log, budgeted_options());
  ASSERT_NE(thread, nullptr);
  core::Scene scene = make_default_scene(dataset.value()->info(), 1.0);
  core::orbit(scene.view.camera, -0.3, 0.4);
  auto streamed = render_sync(*thread, tp.value(), scene, 48, 48);
  ASSERT_TRUE(streamed.ok()) << streamed.error().message;
  auto in_memory = render_sync(*thread, dense_tp, scene, 48, 48, 2);
  ASSERT_TRUE(in_memory.ok()) << in_memory.error().message;
  const auto diff = reference::compare_rgba8(streamed.value()->rgba, in_memory.value()->rgba);
  std::printf("[streamed] tiff stack: psnr %.1f dB, host bricks peak %zu B\n", diff.psnr_db,
              thread->stats().host_brick_peak_bytes);
  EXPECT_GE(diff.psnr_db, 40.0);
  EXPECT_LE(thread->stats().host_brick_peak_bytes, std::size_t{1} << 20);
  EXPECT_EQ(core::compute_histogram(*tp.value()->channels.front()).counts,
            core::compute_histogram(*dense_tp->channels.front()).counts);
}

// RenderJob with the next timepoint to read ahead (a playing series), like render_sync.
testing::ImageResult render_playing(RenderThread& thread, std::shared_ptr<const core::Timepoint> tp,
                                    std::shared_ptr<const core::Timepoint> next, const core::Scene& scene, int size) {
  auto promise = std::make_shared<std::promise<testing::ImageResult>>();
  auto future = promise->get_future();
  RenderJob job;
  job.timepoint = std::move(tp);
  job.prefetch_timepoint = std::move(next);
  job.scene = scene;
  job.width = job.height = size;
  job.on_done = [promise](testing::ImageResult r) { promise->set_value(std::move(r)); };
  thread.submit(1, std::move(job));
  if (future.wait_for(std::chrono::seconds(120)) != std::future_status::ready) {
    return core::make_error(core::ErrorCode::kInternal, "render timed out");
  }
  return future.get();
}

// The loader reads a pass's bricks ahead on its threads, nearest first, under the host budget
// (reads in flight included); the images are byte for byte those of reads on the render thread
// and of the in-memory volume.
TEST(Streamed, TheLoaderReadsBricksAheadAndTheImageStaysExact) {
  io::test::TempDir dir;
  Opened opened, dense;
  ASSERT_TRUE(open_small_streamed_zarr(dir, opened));
  ASSERT_TRUE(open_through_store(dir / "big.ome.zarr", std::size_t{64} << 20, dense, /*want_streamed=*/false));
  auto log = std::make_shared<CapturedLog>();
  auto loaded = testing::start_thread(log, budgeted_options());
  RenderThreadOptions sync_options = budgeted_options();
  sync_options.brick_loader_threads = 0;
  auto synchronous = testing::start_thread(log, sync_options);
  ASSERT_NE(loaded, nullptr);
  ASSERT_NE(synchronous, nullptr);

  core::Scene scene = make_default_scene(opened.info(), 1.0);
  core::orbit(scene.view.camera, 0.4, 0.3);
  scene.channels[0].low_threshold = 0.05f;
  for (int frame = 0; frame < 2; ++frame) {
    auto a = render_sync(*loaded, opened.tp, scene, 48, 48);
    auto b = render_sync(*synchronous, opened.tp, scene, 48, 48);
    auto c = render_sync(*loaded, dense.tp, scene, 48, 48, 2);
    ASSERT_TRUE(a.ok()) << a.error().message;
    ASSERT_TRUE(b.ok()) << b.error().message;
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(a.value()->rgba, b.value()->rgba) << "frame " << frame;
    EXPECT_EQ(a.value()->rgba, c.value()->rgba) << "frame " << frame;
    core::orbit(scene.view.camera, 0.1, 0.0);
    ++scene.revision;
  }
  const RenderStats l = loaded->stats();
  const RenderStats s = synchronous->stats();
  std::printf("[streamed] loader: %llu requests, %llu prefetch hits, %llu drops, %llu waits (%.1f ms), %llu reads, host "
              "peak %zu B; synchronous: %llu reads\n",
              static_cast<unsigned long long>(l.brick_loader_requests),
              static_cast<unsigned long long>(l.brick_loader_prefetch_hits),
              static_cast<unsigned long long>(l.brick_loader_drops), static_cast<unsigned long long>(l.brick_loader_waits),
              static_cast<double>(l.brick_loader_wait_us) / 1000.0, static_cast<unsigned long long>(l.host_brick_reads),
              l.host_brick_peak_bytes, static_cast<unsigned long long>(s.host_brick_reads));
  EXPECT_GT(l.brick_loader_requests, 0u);
  EXPECT_LE(l.host_brick_reads, l.brick_loader_requests) << "every read went through the loader";
  EXPECT_GT(l.brick_loader_waits + l.brick_loader_prefetch_hits, 0u);
  EXPECT_LE(l.host_brick_peak_bytes, std::size_t{1} << 20) << "reads in flight count against the host budget";
  EXPECT_EQ(l.host_brick_read_errors, 0u);
  EXPECT_EQ(s.brick_loader_requests, 0u);
  EXPECT_GT(s.host_brick_reads, 0u);
  EXPECT_EQ(l.gl_errors + s.gl_errors, 0u);
}

// While a series plays, the frame of timepoint t has the loader read the bricks of t + 1 that
// the view shows: they are requested right after the frame and none is read twice.
TEST(Streamed, PlayingReadsTheNextTimepointsBricksAhead) {
  io::test::TempDir dir;
  io::test::write_ome_zarr(dir / "series.ome.zarr", blob_spec(2, 80, 128, 128), 1, {1.0, 0.5, 0.5});
  Opened opened;
  ASSERT_TRUE(open_through_store(dir / "series.ome.zarr", std::size_t{2} << 20, opened));
  auto next = opened.dataset->timepoint(1);
  ASSERT_TRUE(next.ok()) << next.error().message;
  core::Scene scene = make_default_scene(opened.info(), 1.0);
  scene.view.mode = core::RenderMode::kMip;
  auto log = std::make_shared<CapturedLog>();
  RenderStats ahead_first, ahead, plain_first, plain;
  for (bool read_ahead : {true, false}) {
    auto thread = testing::start_thread(log, budgeted_options());
    ASSERT_NE(thread, nullptr);
    auto first = render_playing(*thread, opened.tp, read_ahead ? next.value() : nullptr, scene, 40);
    ASSERT_TRUE(first.ok()) << first.error().message;
    (read_ahead ? ahead_first : plain_first) = thread->stats();
    ++scene.revision;
    auto second = render_sync(*thread, next.value(), scene, 40, 40);
    ASSERT_TRUE(second.ok()) << second.error().message;
    (read_ahead ? ahead : plain) = thread->stats();
  }
  std::printf("[streamed] playing: requests after frame t %llu (read ahead) vs %llu; after t+1 %llu vs %llu; prefetch "
              "hits %llu vs %llu; waits %llu vs %llu\n",
              static_cast<unsigned long long>(ahead_first.brick_loader_requests),
              static_cast<unsigned long long>(plain_first.brick_loader_requests),
              static_cast<unsigned long long>(ahead.brick_loader_requests),
              static_cast<unsigned long long>(plain.brick_loader_requests),
              static_cast<unsigned long long>(ahead.brick_loader_prefetch_hits),
              static_cast<unsigned long long>(plain.brick_loader_prefetch_hits),
              static_cast<unsigned long long>(ahead.brick_loader_waits),
              static_cast<unsigned long long>(plain.brick_loader_waits));
  EXPECT_GT(ahead_first.brick_loader_requests, plain_first.brick_loader_requests) << "t + 1 requested after frame t";
  EXPECT_EQ(ahead.host_brick_reads, plain.host_brick_reads) << "what was read ahead is what t + 1 drew";
  EXPECT_LE(ahead.host_brick_peak_bytes, std::size_t{1} << 20);
  EXPECT_EQ(ahead.brick_loader_drops, 0u);
}

// Zoomed in, then panned: with prefetch_around the bricks just off screen are read after the
// first frame (free host budget only), so the panned frame waits for fewer reads. Measured, not
// asserted (timing); asserted: the images match and the host budget holds.
TEST(Streamed, ReadingAroundTheViewIsMeasuredAndStaysInTheBudget) {
  io::test::TempDir dir;
  Opened opened;
  ASSERT_TRUE(open_small_streamed_zarr(dir, opened));
  core::Scene scene = make_default_scene(opened.info(), 1.0);
  core::zoom(scene.view.camera, 3.0);
  auto log = std::make_shared<CapturedLog>();
  std::vector<std::uint8_t> panned_images[2];
  RenderStats before_pan[2], after_pan[2];
  for (int around = 0; around < 2; ++around) {
    RenderThreadOptions options = budgeted_options();
    options.host_brick_cache_mb = 4;  // room beyond the view: the whole 2.5 MiB volume fits
    options.prefetch_around = around != 0;
    auto thread = testing::start_thread(log, options);
    ASSERT_NE(thread, nullptr);
    core::Scene view = scene;
    auto first = render_sync(*thread, opened.tp, view, 48, 48);
    ASSERT_TRUE(first.ok()) << first.error().message;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the loader reads around meanwhile
    before_pan[around] = thread->stats();
    core::pan(view.view.camera, 0.25, 0.0);
    ++view.revision;
    auto panned = render_sync(*thread, opened.tp, view, 48, 48);
    ASSERT_TRUE(panned.ok()) << panned.error().message;
    after_pan[around] = thread->stats();
    panned_images[around] = panned.value()->rgba;
    EXPECT_LE(after_pan[around].host_brick_peak_bytes, std::size_t{4} << 20);
  }
  for (int around = 0; around < 2; ++around) {
    const RenderStats& b = before_pan[around];
    const RenderStats& a = after_pan[around];
    std::printf("[streamed] around %s: first frame %llu requests; panned frame %llu waits (%.1f ms), %llu prefetch hits\n",
                around ? "on " : "off", static_cast<unsigned long long>(b.brick_loader_requests),
                static_cast<unsigned long long>(a.brick_loader_waits - b.brick_loader_waits),
                static_cast<double>(a.brick_loader_wait_us - b.brick_loader_wait_us) / 1000.0,
                static_cast<unsigned long long>(a.brick_loader_prefetch_hits - b.brick_loader_prefetch_hits));
  }
  EXPECT_GT(before_pan[1].brick_loader_requests, before_pan[0].brick_loader_requests) << "bricks around were requested";
  EXPECT_EQ(panned_images[0], panned_images[1]);
}

// Empty-space skipping inside streamed bricks (issue #9 p1/p3): a streamed channel's cells come
// from its open-time range grid, so its brick passes step over the empty cells inside their brick;
// the image is byte-equal to the render without skipping in DVR and MIP, the grid is kept while
// the camera moves and rebuilt when a threshold changes. The bricks the first frame reads make
// their cells exact: the next frame rebuilds its grid once and skips more of the same view. In a
// float channel, +Inf voxels (drawn as the channel's max) in empty space and NaN voxels (drawn
// as 0) keep their cells occupied.
TEST(Streamed, EmptySpaceSkippingInsideStreamedBricksKeepsTheImage) {
  io::test::TempDir dir;
  io::test::write_ome_zarr(dir / "u16.ome.zarr", blob_spec(1, 80, 128, 128), 1, {1.0, 0.5, 0.5});
  io::test::ZarrSpec float_spec = blob_spec(1, 80, 128, 128);
  float_spec.dtype = "<f4";  // 5 MiB
  float_spec.value = [](const std::vector<std::int64_t>& i) {
    const std::int64_t z = i[2], y = i[3], x = i[4];
    if (z >= 60 && z < 63 && y >= 20 && y < 23 && x >= 100 && x < 103) return std::numeric_limits<double>::infinity();
    if (z >= 30 && z < 34 && y >= 68 && y < 72 && x >= 58 && x < 62) return std::numeric_limits<double>::quiet_NaN();
    if (z == 10 && y == 110 && x == 20) return std::numeric_limits<double>::quiet_NaN();
    return blobs(i);
  };
  io::test::write_ome_zarr(dir / "f32.ome.zarr", float_spec, 1, {1.0, 0.5, 0.5});

  RenderThreadOptions resident = budgeted_options();
  resident.gpu_budget_mb = 16;  // every brick stays resident: only the first frame of a file reads
  resident.host_brick_cache_mb = 16;
  testing::SkippingAndPlain threads(resident);
  ASSERT_TRUE(threads.skipping && threads.plain);
  auto& skipping = threads.skipping;
  auto& plain = threads.plain;

  for (const char* file : {"u16.ome.zarr", "f32.ome.zarr"}) {
    Opened opened;
    ASSERT_TRUE(open_through_store(dir / file, std::size_t{2} << 20, opened)) << file;
    ASSERT_NE(core::surveyed_source(*opened.tp->channels.front()), nullptr) << file;
    for (core::RenderMode mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
      const std::string name = std::string(file) + (mode == core::RenderMode::kMip ? " mip" : " dvr");
      core::Scene scene = make_default_scene(opened.info(), 1.0);
      core::orbit(scene.view.camera, 0.4, 0.3);
      scene.view.mode = mode;
      // Thresholds of their own per mode: a grid built under the same inputs is kept across modes.
      const bool mip = mode == core::RenderMode::kMip;
      scene.channels[0].low_threshold = mip ? 0.06f : 0.05f;
      scene.channels[0].soft_threshold = 0.02f;
      // DVR comes first: its first frame reads the bricks, refining the cells (MIP finds them so).
      const std::vector<testing::OccupancyStep> steps = {
          {"first frame", [](core::Scene&) {}, true},
          // A colour change keeps the samples (and the grid's inputs) but draws the frame again.
          {"same view", [](core::Scene& x) { x.channels[0].color = glm::vec3(0.9f, 0.7f, 0.3f); }, !mip},
          {"orbit", [](core::Scene& x) { core::orbit(x.view.camera, 0.3, 0.1); }, false},
          {"orbit again", [](core::Scene& x) { core::orbit(x.view.camera, -0.2, 0.2); }, false},
          {"threshold", [mip](core::Scene& x) { x.channels[0].low_threshold = mip ? 0.25f : 0.2f; }, true},
      };
      std::uint64_t first_skipped = 0;
      for (const testing::OccupancyStep& step : steps) {
        step.change(scene);
        ++scene.revision;
        const RenderStats before = skipping->stats();
        auto a = render_sync(*skipping, opened.tp, scene, 48, 48);
        auto b = render_sync(*plain, opened.tp, scene, 48, 48);
        ASSERT_TRUE(a.ok()) << a.error().message;
        ASSERT_TRUE(b.ok()) << b.error().message;
        const RenderStats after = skipping->stats();
        const auto skipped = after.samples_skipped - before.samples_skipped;
        const auto passes = after.brick_passes_skipping - before.brick_passes_skipping;
        std::printf("[streamed-skip] %-18s %-12s %llu samples skipped in %llu of %llu brick passes\n", name.c_str(), step.name,
                    static_cast<unsigned long long>(skipped), static_cast<unsigned long long>(passes),
                    static_cast<unsigned long long>(after.bricks_drawn - before.bricks_drawn));
        EXPECT_EQ(after.bricked_frames, before.bricked_frames + 1) << name << " " << step.name;
        EXPECT_GT(passes, 0u) << name << " " << step.name;
        EXPECT_GT(skipped, 1000u) << name << " " << step.name;
        EXPECT_EQ(after.occupancy_builds - before.occupancy_builds, step.rebuilds ? 1u : 0u) << name << " " << step.name;
        if (!step.rebuilds) {
          EXPECT_GT(after.occupancy_reuses, before.occupancy_reuses) << name << " " << step.name;
        }
        EXPECT_EQ(a.value()->rgba, b.value()->rgba) << name << " " << step.name;
        if (&step == &steps[0]) first_skipped = skipped;
        if (&step == &steps[1]) {
          if (mip) {
            EXPECT_EQ(skipped, first_skipped) << name << ": the same cells";
          } else {
            EXPECT_GT(skipped, first_skipped) << name << ": exact cells skip more";
          }
        }
      }
    }
  }
  EXPECT_EQ(plain->stats().brick_passes_skipping, 0u);
  EXPECT_EQ(plain->stats().occupancy_builds, 0u);
  EXPECT_EQ(skipping->stats().gl_errors + plain->stats().gl_errors, 0u);
  EXPECT_FALSE(threads.log->contains("GL error"));
}

// A pass over a streamed channel and an in-memory one of the same dims (depth mix: one pass of
// both) reads one grid: their cells are of one size, so the pass still skips, byte-exactly.
TEST(Streamed, APassMixingStreamedAndInMemoryChannelsSkipsOverOneGrid) {
  io::test::TempDir dir;
  Opened streamed, dense;
  ASSERT_TRUE(open_small_streamed_zarr(dir, streamed));
  ASSERT_TRUE(open_through_store(dir / "big.ome.zarr", std::size_t{64} << 20, dense, /*want_streamed=*/false));
  auto mixed = std::make_shared<core::Timepoint>();
  mixed->channels = {streamed.tp->channels.front(), dense.tp->channels.front()};
  core::DatasetInfo info = streamed.info();
  info.channel_count = 2;
  info.channels.resize(2);
  RenderThreadOptions resident = budgeted_options();
  resident.gpu_budget_mb = 16;
  resident.host_brick_cache_mb = 16;
  testing::SkippingAndPlain threads(resident);
  ASSERT_TRUE(threads.skipping && threads.plain);
  for (core::RenderMode mode : {core::RenderMode::kDvr, core::RenderMode::kMip}) {
    core::Scene scene = make_default_scene(info, 1.0);
    core::orbit(scene.view.camera, -0.3, 0.5);
    scene.view.mode = mode;
    scene.view.channel_mix = core::ChannelMix::kDepth;
    scene.channels[0].low_threshold = 0.05f;
    scene.channels[1].low_threshold = 0.3f;
    const RenderStats before = threads.skipping->stats();
    auto a = render_sync(*threads.skipping, mixed, scene, 48, 48);
    auto b = render_sync(*threads.plain, mixed, scene, 48, 48);
    ASSERT_TRUE(a.ok()) << a.error().message;
    ASSERT_TRUE(b.ok()) << b.error().message;
    const RenderStats after = threads.skipping->stats();
    EXPECT_EQ(after.bricked_frames, before.bricked_frames + 1);
    EXPECT_GT(after.brick_passes_skipping, before.brick_passes_skipping);
    EXPECT_GT(after.samples_skipped - before.samples_skipped, 1000u);
    EXPECT_EQ(a.value()->rgba, b.value()->rgba) << (mode == core::RenderMode::kMip ? "mip" : "dvr");
  }
  EXPECT_EQ(threads.skipping->stats().gl_errors + threads.plain->stats().gl_errors, 0u);
}

TEST(Streamed, PathsThatNeedTheWholeChannelRefuseAStreamedOne) {
  io::test::TempDir dir;
  Opened opened;
  ASSERT_TRUE(open_small_streamed_zarr(dir, opened));
  const auto& tp = opened.tp;
  core::Scene scene = make_default_scene(opened.info(), 1.0);

  // Equalization and the SPEC §4 overlays are drawn in bricks too (BrickedEqualsWhole compares
  // them with the whole path): a streamed channel renders them.
  auto log = std::make_shared<CapturedLog>();
  auto thread = testing::start_thread(log, budgeted_options());
  ASSERT_NE(thread, nullptr);
  core::Scene equalized = scene;
  equalized.view.tone.equalization = 0.5f;
  equalized.view.shadow_overlay = 0.8f;
  auto plain = render_sync(*thread, tp, scene, 32, 32);
  auto drawn = render_sync(*thread, tp, equalized, 32, 32);
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  ASSERT_TRUE(drawn.ok()) << drawn.error().message;
  EXPECT_NE(plain.value()->rgba, drawn.value()->rgba) << "the 2D passes changed the image";

  // The probe needs no whole channel: it reads the ray's tiles through the source.
  auto probe = probe_view(*tp, scene, 32, 32, 0.5, 0.5);
  EXPECT_TRUE(probe.ok()) << probe.error().message;
  EXPECT_FALSE(core::require_in_memory(*tp, "labels").ok());
  EXPECT_EQ(thread->stats().gl_errors, 0u);
}

}  // namespace
}  // namespace fluocast::render
