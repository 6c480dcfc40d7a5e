// Paint selection and the value probe on streamed channels (issue #9 p5): a channel larger than
// the host budget (core::Volume::streamed) keeps a sparse mask (segment/sparse_mask.hpp). The same
// strokes on the streamed channel and on the same channel in memory (bricked) give the same
// masks and statistics, undo/redo/clear work on the sparse history, only the strokes' boxes are
// read from the source, the tinted frames match, empty mask bricks are culled before any read,
// strokes over the bounds are refused with the selection kept, and the probe reads the ray only
// and answers what it answers on the in-memory channel.
#include <atomic>
#include <condition_variable>
#include <future>
#include <mutex>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "render/brick_layout.hpp"
#include "render/probe.hpp"
#include "io/tiff_writer.hpp"
#include "segment/selection_export.hpp"
#include "segment/sparse_mask.hpp"
#include "segment/sparse_mask_file.hpp"
#include "selection_gl_fixture.hpp"

namespace fluocast::segment {
namespace {

using namespace selection_test;

// A channel "on disk": the dense volume read box by box, counting what is read.
class CountingSource final : public core::VoxelSource {
 public:
  explicit CountingSource(std::shared_ptr<const core::Volume> dense) : dense_(std::move(dense)) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    const std::size_t voxels = static_cast<std::size_t>(size.x) * size.y * size.z;
    reads_ += 1;
    voxels_read_ += voxels;
    std::size_t seen = largest_box_.load();
    while (voxels > seen && !largest_box_.compare_exchange_weak(seen, voxels)) {
    }
    return dense_->read_box(origin, size, out);
  }
  std::size_t reads() const { return reads_; }
  std::size_t voxels_read() const { return voxels_read_; }
  std::size_t largest_box() const { return largest_box_; }
  void reset() const {
    reads_ = 0;
    voxels_read_ = 0;
    largest_box_ = 0;
  }

 private:
  std::shared_ptr<const core::Volume> dense_;
  mutable std::atomic<std::size_t> reads_{0};
  mutable std::atomic<std::size_t> voxels_read_{0};
  mutable std::atomic<std::size_t> largest_box_{0};
};

struct StreamedFixture {
  Fixture f;  // the streamed timepoint (same scene)
  std::shared_ptr<const CountingSource> source;
};

StreamedFixture streamed_twin(const Fixture& dense) {
  const core::Volume& v = *dense.tp->channels[0];
  StreamedFixture s;
  s.source = std::make_shared<CountingSource>(dense.tp->channels[0]);
  auto streamed = std::make_shared<core::Volume>(core::Volume::streamed(v.dims(), v.type(), v.spacing_um(), s.source));
  streamed->set_significant_bits(v.significant_bits());
  streamed->set_range(v.min_value(), v.max_value());
  s.f = dense;
  s.f.tp = std::make_shared<core::Timepoint>();
  s.f.tp->channels.push_back(std::move(streamed));
  return s;
}

StrokeSpec on(const Fixture& f, StrokeSpec spec) {
  spec.timepoint = f.tp;
  return spec;
}

// The mask of an outcome as a dense u8 volume (a streamed one read whole: test only).
core::Volume dense_mask(const SelectionOutcome& out) {
  core::Volume dense(out.mask->dims(), core::DataType::kU8, out.mask->spacing_um());
  EXPECT_TRUE(out.mask->read_box(glm::ivec3(0), out.mask->dims(), dense.bytes()).ok());
  return dense;
}

void expect_same_selection(const SelectionOutcome& streamed, const SelectionOutcome& memory, const char* step) {
  ASSERT_TRUE(streamed.mask && memory.mask) << step;
  EXPECT_TRUE(streamed.mask->is_streamed()) << step << ": a sparse mask, not a whole one";
  EXPECT_NE(sparse_mask_of(*streamed.mask), nullptr) << step;
  const core::Volume a = dense_mask(streamed);
  const std::size_t differing = reference::count_differing(a, *memory.mask, 0);
  std::printf("[streamed-selection] %-8s selected %zu / %zu, differing voxels %zu, mean %.6f / %.6f\n", step,
              streamed.stats.selected_voxels, memory.stats.selected_voxels, differing, streamed.stats.mean_intensity,
              memory.stats.mean_intensity);
  EXPECT_EQ(differing, 0u) << step;
  EXPECT_EQ(streamed.stats.selected_voxels, memory.stats.selected_voxels) << step;
  EXPECT_NEAR(streamed.stats.mask_sum, memory.stats.mask_sum, 1e-6) << step;
  EXPECT_NEAR(streamed.stats.mean_intensity, memory.stats.mean_intensity, 1e-9) << step;
  EXPECT_NEAR(streamed.stats.selected_volume_um3, memory.stats.selected_volume_um3, 1e-6) << step;
  if (!memory.stats.empty()) {
    EXPECT_EQ(streamed.stats.bbox_lo, memory.stats.bbox_lo) << step;
    EXPECT_EQ(streamed.stats.bbox_hi, memory.stats.bbox_hi) << step;
  }
  EXPECT_EQ(streamed.undo_steps, memory.undo_steps) << step;
  EXPECT_EQ(streamed.redo_steps, memory.redo_steps) << step;
}

TEST(StreamedSelection, StrokesEqualTheInMemoryChannelAndReadOnlyTheirBoxes) {
  render::RenderThreadOptions options;
  options.brick_size = 16;  // 64x64x32 -> 4 x 4 x 2 render bricks on both sides
  auto memory = start(options);
  auto streamed = start(options);
  ASSERT_TRUE(memory && streamed);
  const Fixture f = make_fixture({64, 64, 32});
  const StreamedFixture s = streamed_twin(f);
  const std::size_t voxels = f.tp->channels[0]->voxel_count();

  const double ax = 16.0, az = 16.0, bx = 64 * 0.7, bz = 32 * 0.3;
  struct Step {
    const char* name;
    std::function<render::ComputeJob(SelectionDone)> memory_job;
    std::function<render::ComputeJob(SelectionDone)> streamed_job;
  };
  const auto both_stroke = [&](const char* name, StrokeSpec spec) {
    return Step{name, stroke(on(f, spec)), stroke(on(s.f, spec))};
  };
  const auto both_command = [&](const char* name, MaskCommand c) {
    return Step{name, command(f, c), command(s.f, c)};
  };
  const std::vector<Step> steps = {
      both_stroke("select", stroke_spec(f, BrushType::kSelect, ax, az, 6.0, 58.0)),
      both_stroke("append", stroke_spec(f, BrushType::kAppend, bx, bz, 14.0, 50.0)),
      both_stroke("erase", stroke_spec(f, BrushType::kErase, ax, az, 20.0, 36.0)),
      both_command("undo", MaskCommand::kUndo),
      both_command("redo", MaskCommand::kRedo),
      both_command("undo2", MaskCommand::kUndo),
      both_command("clear", MaskCommand::kClear),
      both_command("undo3", MaskCommand::kUndo),
      both_command("query", MaskCommand::kQuery),
  };
  for (const Step& step : steps) {
    s.source->reset();
    auto m = run_job(*memory, step.memory_job);
    auto st = run_job(*streamed, step.streamed_job);
    ASSERT_TRUE(m.ok()) << step.name << ": " << m.error().message;
    ASSERT_TRUE(st.ok()) << step.name << ": " << st.error().message;
    expect_same_selection(*st, *m, step.name);
    std::printf("[streamed-selection] %-8s channel reads %zu, voxels read %zu (largest box %zu) of %zu\n", step.name,
                s.source->reads(), s.source->voxels_read(), s.source->largest_box(), voxels);
    if (std::string(step.name) == "select") {
      EXPECT_GT(st->stats.selected_voxels, 1000u);
      EXPECT_LT(st->stats.bbox_lo.x, 16);  // across render and sparse brick borders
      EXPECT_GE(st->stats.bbox_hi.x, 16);
      EXPECT_LT(st->stats.bbox_lo.z, 16);
      EXPECT_GE(st->stats.bbox_hi.z, 16);
    }
    if (std::string(step.name) == "append") {
      // Tube B's stroke reads its working box only, never the whole channel.
      EXPECT_GT(s.source->reads(), 0u);
      EXPECT_LT(s.source->largest_box(), voxels);
    }
    if (step.name[0] == 'u' || step.name[0] == 'r' || step.name[0] == 'c' || step.name[0] == 'q') {
      EXPECT_EQ(s.source->reads(), 0u) << step.name << ": commands need no channel voxels (sums per brick)";
    }
  }

  // The sparse mask culls render bricks holding no selection: its ranges equal the dense mask's.
  auto last = run_job(*streamed, command(s.f, MaskCommand::kQuery));
  auto last_memory = run_job(*memory, command(f, MaskCommand::kQuery));
  ASSERT_TRUE(last.ok() && last_memory.ok());
  const render::BrickLayout layout = render::make_brick_layout(f.tp->channels[0]->dims(), 16);
  const auto sparse_ranges = render::brick_value_ranges(*last->mask, layout);
  const auto dense_ranges = render::brick_value_ranges(*last_memory->mask, layout);
  EXPECT_EQ(sparse_ranges, dense_ranges);
  const std::size_t empty =
      static_cast<std::size_t>(std::count_if(layout.bricks.begin(), layout.bricks.end(), [&, i = std::size_t{0}](const auto&) mutable {
        return !(sparse_ranges[2 * i++ + 1] > 0.0f);
      }));
  std::printf("[streamed-selection] mask: %zu of %zu sparse bricks allocated, %zu of %zu render bricks empty\n",
              sparse_mask_of(*last->mask)->allocated_bricks(),
              static_cast<std::size_t>(sparse_mask_of(*last->mask)->grid().x * sparse_mask_of(*last->mask)->grid().y *
                                       sparse_mask_of(*last->mask)->grid().z),
              empty, layout.bricks.size());
  EXPECT_GT(empty, 0u);

  // Tinted frames: streamed == in memory (both bricked).
  core::Scene dvr = f.scene;
  core::orbit(dvr.view.camera, 0.4, 0.5);
  core::Scene mip = dvr;
  mip.view.mode = core::RenderMode::kMip;
  for (const core::Scene* scene : {&dvr, &mip}) {
    auto a = render(*streamed, s.f.tp, *scene);
    auto b = render(*memory, f.tp, *scene);
    ASSERT_TRUE(a.ok()) << a.error().message;
    ASSERT_TRUE(b.ok()) << b.error().message;
    const auto diff = reference::compare_rgba8(a.value()->rgba, b.value()->rgba);
    std::printf("[streamed-selection] %s tinted frame: psnr %.1f dB max_abs %.0f\n",
                scene->view.mode == core::RenderMode::kMip ? "mip" : "dvr", diff.psnr_db, diff.max_abs);
    EXPECT_GE(diff.psnr_db, 40.0);
  }
  const auto stats = streamed->stats();
  EXPECT_EQ(stats.texture_bytes, 0u) << "no whole texture for the streamed channel or its mask";
  EXPECT_GE(stats.bricked_frames, 2u);
  EXPECT_EQ(stats.gl_errors, 0u);

  // A restart: the selection's file (only its painted bricks) read back and restored on a fresh
  // render thread gives the same voxels and statistics without reading the channel; restored on
  // the channel in memory it becomes that channel's dense selection, again the same voxels.
  const auto path = std::filesystem::path(::testing::TempDir()) / ("streamed-" + std::to_string(::getpid()) + ".fsm");
  ASSERT_TRUE(write_sparse_mask(path, *sparse_mask_of(*last->mask)).ok());
  auto stored = read_sparse_mask(path, f.tp->channels[0]->dims(), StreamedSelectionLimits{}.max_mask_bytes);
  std::filesystem::remove(path);
  ASSERT_TRUE(stored.ok()) << stored.error().message;
  const auto restore_on = [&](render::RenderThread& thread, const Fixture& fixture) {
    return run_job(thread, [&](SelectionDone done) {
      MaskCommandSpec spec;
      spec.timepoint = fixture.tp;
      spec.command = MaskCommand::kRestore;
      spec.restore = sparse_mask_volume(*stored);
      return make_mask_command_job(spec, std::move(done));
    });
  };
  auto restarted = start(options);
  ASSERT_TRUE(restarted);
  s.source->reset();
  auto after_restart = restore_on(*restarted, s.f);
  ASSERT_TRUE(after_restart.ok()) << after_restart.error().message;
  EXPECT_EQ(s.source->reads(), 0u) << "the stored sums need no channel voxels";
  auto in_memory = restore_on(*memory, f);
  ASSERT_TRUE(in_memory.ok()) << in_memory.error().message;
  EXPECT_EQ(sparse_mask_of(*in_memory->mask), nullptr) << "dense on the channel in memory";
  const core::Volume before = dense_mask(*last);
  for (const SelectionOutcome* restored : {&*after_restart, &*in_memory}) {
    EXPECT_EQ(reference::count_differing(dense_mask(*restored), before, 0), 0u) << "voxel for voxel";
    EXPECT_EQ(restored->stats.selected_voxels, last->stats.selected_voxels);
    EXPECT_NEAR(restored->stats.mean_intensity, last->stats.mean_intensity, 1e-9);
    EXPECT_EQ(restored->stats.bbox_lo, last->stats.bbox_lo);
    EXPECT_EQ(restored->stats.bbox_hi, last->stats.bbox_hi);
  }
  EXPECT_EQ(restarted->stats().gl_errors, 0u);
}

// The bounds: a stroke whose mask would exceed max_mask_bytes, or whose working box would exceed
// max_box_bytes, is refused clearly and the selection (and its undo step count) is unchanged.
// A channel "on disk" whose large reads (a stroke's working box; render bricks are smaller) wait
// for a gate, as a slow disk would. The gate opens by itself after a while, so a renderer that
// waits in the read (the render thread before issue #9's change) fails the test instead of
// hanging it.
class GatedSource final : public core::VoxelSource {
 public:
  GatedSource(std::shared_ptr<const core::Volume> dense, std::size_t gate_above)
      : dense_(std::move(dense)), gate_above_(gate_above) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    const std::size_t voxels = static_cast<std::size_t>(size.x) * size.y * size.z;
    if (voxels > gate_above_) {
      std::unique_lock lock(mutex_);
      ++waiting_;
      changed_.notify_all();
      changed_.wait_for(lock, 30s, [this] { return open_; });
      --waiting_;
    }
    return dense_->read_box(origin, size, out);
  }
  bool wait_until_waiting(std::chrono::seconds timeout) const {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, timeout, [this] { return waiting_ > 0; });
  }
  int waiting() const {
    std::lock_guard lock(mutex_);
    return waiting_;
  }
  void open() const {
    std::lock_guard lock(mutex_);
    open_ = true;
    changed_.notify_all();
  }

 private:
  std::shared_ptr<const core::Volume> dense_;
  std::size_t gate_above_;
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  mutable int waiting_ = 0;
  mutable bool open_ = false;
};

TEST(StreamedSelection, FramesKeepComingWhileAStrokesBoxIsReadAndTheStrokeIsUnchanged) {
  render::RenderThreadOptions options;
  options.brick_size = 16;  // render bricks read 20^3 voxels at most (with their apron); the stroke's box more
  auto memory = start(options);
  auto streamed = start(options);
  ASSERT_TRUE(memory && streamed);
  const Fixture f = make_fixture({64, 64, 32});
  const core::Volume& v = *f.tp->channels[0];
  auto source = std::make_shared<GatedSource>(f.tp->channels[0], 20 * 20 * 20);
  auto volume = std::make_shared<core::Volume>(core::Volume::streamed(v.dims(), v.type(), v.spacing_um(), source));
  volume->set_significant_bits(v.significant_bits());
  volume->set_range(v.min_value(), v.max_value());
  Fixture s = f;
  s.tp = std::make_shared<core::Timepoint>();
  s.tp->channels.push_back(std::move(volume));

  const StrokeSpec spec = stroke_spec(f, BrushType::kSelect, 16.0, 16.0, 6.0, 58.0);
  auto expected = run_job(*memory, stroke(on(f, spec)));
  ASSERT_TRUE(expected.ok()) << expected.error().message;
  auto promise = std::make_shared<std::promise<Outcome>>();
  auto future = promise->get_future();
  streamed->submit_compute(kKey, stroke(on(s, spec))([promise](Outcome r) { promise->set_value(std::move(r)); }));
  ASSERT_TRUE(source->wait_until_waiting(60s)) << "the stroke reads its working box";
  // The render thread draws while the box is still being read.
  auto frame = render(*streamed, s.tp, s.scene);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_EQ(source->waiting(), 1) << "the frame came while the stroke's read still waited";
  source->open();
  ASSERT_EQ(future.wait_for(120s), std::future_status::ready);
  auto outcome = future.get();
  ASSERT_TRUE(outcome.ok()) << outcome.error().message;
  expect_same_selection(*outcome, *expected, "select");
  EXPECT_GT(outcome->stats.selected_voxels, 1000u);
}

TEST(StreamedSelection, StrokesOverTheBoundsAreRefusedAndNothingIsLost) {
  render::RenderThreadOptions options;
  options.brick_size = 16;
  auto thread = start(options);
  ASSERT_TRUE(thread);
  const Fixture dense = make_fixture({128, 128, 32});
  const StreamedFixture s = streamed_twin(dense);
  const std::size_t voxels = dense.tp->channels[0]->voxel_count();

  // A short stroke on tube A: the mask holds the bricks it painted, the stroke read its box only.
  StrokeSpec small = on(s.f, stroke_spec(dense, BrushType::kSelect, 32.0, 16.0, 40.0, 50.0, 4.0));
  auto first = run_job(*thread, stroke(small));
  ASSERT_TRUE(first.ok()) << first.error().message;
  ASSERT_GT(first->stats.selected_voxels, 0u);
  const SparseMask& sparse = *sparse_mask_of(*first->mask);
  const std::size_t held = sparse.bytes();
  const auto grid = static_cast<std::size_t>(sparse.grid().x * sparse.grid().y * sparse.grid().z);
  std::printf("[streamed-selection] short stroke: %zu voxels selected, %zu of %zu mask bricks (%zu B), "
              "largest channel box read %zu of %zu voxels\n",
              first->stats.selected_voxels, sparse.allocated_bricks(), grid, held, s.source->largest_box(), voxels);
  EXPECT_LT(sparse.allocated_bricks(), grid / 2);
  EXPECT_LT(s.source->voxels_read(), voxels / 2);

  StrokeSpec big = on(s.f, stroke_spec(dense, BrushType::kAppend, 128 * 0.7, 32 * 0.3, 20.0, 108.0));
  big.streamed.max_mask_bytes = held + SparseMask::brick_bytes() / 2;  // no room for another brick
  auto refused = run_job(*thread, stroke(big));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(refused.error().message.find("streamed from disk"), std::string::npos) << refused.error().message;
  EXPECT_NE(refused.error().message.find("unchanged"), std::string::npos) << refused.error().message;

  StrokeSpec wide = on(s.f, stroke_spec(dense, BrushType::kAppend, 128 * 0.7, 32 * 0.3, 20.0, 108.0));
  wide.streamed.max_box_bytes = 64 * 1024;
  auto too_wide = run_job(*thread, stroke(wide));
  ASSERT_FALSE(too_wide.ok());
  EXPECT_EQ(too_wide.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(too_wide.error().message.find("working box"), std::string::npos) << too_wide.error().message;

  auto query = run_job(*thread, command(s.f, MaskCommand::kQuery));
  ASSERT_TRUE(query.ok()) << query.error().message;
  EXPECT_EQ(query->stats.selected_voxels, first->stats.selected_voxels);
  EXPECT_EQ(query->undo_steps, first->undo_steps);
  EXPECT_EQ(reference::count_differing(dense_mask(*query), dense_mask(*first), 0), 0u);

  // Within the bounds the same stroke goes through, and its TIFF export (plane by plane) is the
  // file the whole mask's export writes.
  auto ok = run_job(*thread, stroke(on(s.f, stroke_spec(dense, BrushType::kAppend, 128 * 0.7, 32 * 0.3, 20.0, 108.0))));
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_GT(ok->stats.selected_voxels, first->stats.selected_voxels);
  auto stats = compute_mask_stats(*ok->mask);
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->selected_voxels, ok->stats.selected_voxels);
  auto binary = binarize_mask(*ok->mask);
  ASSERT_FALSE(binary.ok()) << "binarize_mask still needs a whole mask";
  EXPECT_EQ(binary.error().code, core::ErrorCode::kUnsupported);
  auto dense_binary = binarize_mask(dense_mask(*ok));
  ASSERT_TRUE(dense_binary.ok());
  const auto folder = std::filesystem::path(::testing::TempDir());
  const auto streamed_tiff = folder / ("streamed-export-" + std::to_string(::getpid()) + ".tif");
  const auto dense_tiff = folder / ("dense-export-" + std::to_string(::getpid()) + ".tif");
  ASSERT_TRUE(write_selection_tiff(streamed_tiff, *ok->mask).ok());
  ASSERT_TRUE(io::write_tiff(dense_tiff, *dense_binary).ok());
  const auto read_all = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  const std::string exported = read_all(streamed_tiff);
  EXPECT_FALSE(exported.empty());
  EXPECT_EQ(exported, read_all(dense_tiff)) << "the streamed export is the dense export's file";
  std::filesystem::remove(streamed_tiff);
  std::filesystem::remove(dense_tiff);
  EXPECT_EQ(thread->stats().gl_errors, 0u);
}

// The probe on a streamed channel reads the ray's tiles only and answers exactly what it answers
// on the channel in memory (DVR and MIP, with a gradient-modulated transfer function).
TEST(StreamedSelection, ProbeReadsOnlyTheRayAndEqualsTheInMemoryProbe) {
  const Fixture dense = make_fixture({128, 128, 64});  // 32 probe tiles (CPU only: no GL here)
  const StreamedFixture s = streamed_twin(dense);
  const std::size_t voxels = dense.tp->channels[0]->voxel_count();
  core::Scene dvr = dense.scene;
  core::orbit(dvr.view.camera, 0.4, 0.5);
  core::Scene mip = dvr;
  mip.view.mode = core::RenderMode::kMip;
  core::Scene shaded = dvr;
  shaded.channels[0].shading = true;
  int hits = 0;
  std::size_t max_read = 0;
  for (const core::Scene* scene : {&dvr, &mip, &shaded}) {
    for (double x = 0.1; x < 0.95; x += 0.12) {
      for (double y = 0.1; y < 0.95; y += 0.12) {
        s.source->reset();
        auto a = render::probe_view(*s.f.tp, *scene, kView, kView, x, y);
        auto b = render::probe_view(*dense.tp, *scene, kView, kView, x, y);
        ASSERT_TRUE(a.ok()) << a.error().message;
        ASSERT_TRUE(b.ok()) << b.error().message;
        EXPECT_EQ(a->hit, b->hit);
        EXPECT_EQ(a->voxel, b->voxel);
        ASSERT_EQ(a->channels.size(), b->channels.size());
        EXPECT_EQ(a->channels[0].raw, b->channels[0].raw);
        EXPECT_EQ(a->channels[0].x, b->channels[0].x);
        EXPECT_EQ(a->channels[0].t, b->channels[0].t);
        EXPECT_EQ(a->channels[0].position, b->channels[0].position);
        EXPECT_LE(s.source->voxels_read(), voxels / 4) << "the ray's tiles, not the channel";
        max_read = std::max(max_read, s.source->voxels_read());
        hits += a->hit ? 1 : 0;
      }
    }
  }
  std::printf("[streamed-selection] probe: %d of 147 probes hit; at most %zu of %zu voxels read per probe\n", hits,
              max_read, voxels);
  EXPECT_GE(hits, 10);
}

}  // namespace
}  // namespace fluocast::segment
