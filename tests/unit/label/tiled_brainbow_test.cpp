// Issue #9 p5: Synthetic Brainbow tile by tile (label/tiled_brainbow) on a channel that cannot be
// labelled whole. On the touching-cells scenes of the Brainbow tests, tiles of 32³ (a third of the
// cells cut by tile faces) stitched over a halo of 2 or more voxels (4 on the bench's larger
// scene) keep issue #8's bounds (count within 10 % of the whole-volume run of the same seed,
// matched IoU ≥ 0.8 against the cells, as good as the whole run to 0.03) and agree with the whole
// run about as well as the whole run with another seed does (how that changes with the halo is
// printed); a seed reproduces a run; the
// table equals analyze_components of the stitched IDs; tiles the range grid shows below the
// threshold are never read from a streamed channel; the bounds, bad options, the add order and
// cancelling are clear errors.
#include <atomic>
#include <cstdio>
#include <functional>
#include <map>
#include <mutex>
#include <vector>

#include <glm/vector_relational.hpp>
#include <gtest/gtest.h>

#include "core/value_range_grid.hpp"
#include "label/components.hpp"
#include "label/tiled_brainbow.hpp"
#include "synthetic_cells.hpp"

namespace fluocast::label {
namespace {

struct Scene {
  reference::Rendered rendered;
  std::shared_ptr<const core::Volume> channel;
  BrainbowParams params;
};

// 8×8×3 touching cells of 12×12×16 voxels: tile faces at 32 and 64 cut a third of them.
Scene touching_cells(std::uint32_t seed) {
  auto scene = reference::make_touching_cells({96, 96, 48}, 8, 8, 3, seed);
  scene.noise_amplitude = 0.04;
  Scene out{reference::render_cells(scene), nullptr, {}};
  out.channel = std::make_shared<const core::Volume>(out.rendered.volume);
  out.params.seed = seed;
  out.params.passes = reference::cell_scene_passes();
  return out;
}

LabelVolume dense_of(const render::HostLabelIds& ids, glm::dvec3 spacing) {
  LabelVolume out(ids.dims(), spacing);
  ids.read_box({0, 0, 0}, out.dims, out.ids);
  return out;
}


TiledBrainbowOptions tiles_of(int core, int halo) {
  TiledBrainbowOptions o;
  o.tile_core = core;
  o.halo = halo;
  return o;
}

TEST(TiledBrainbow, AgreesWithTheWholeVolumeRunFromAHaloOfTwo) {
  for (const std::uint32_t seed : {3u, 11u}) {
    const Scene s = touching_cells(seed);
    auto whole = run_brainbow_cpu(*s.channel, s.params);
    ASSERT_TRUE(whole.ok());
    const LabelVolume whole_ids = compact_ids(*whole);
    const auto whole_truth = reference::match_to_truth(whole_ids, s.rendered.truth);
    // How far two whole runs differ by their seed alone: the scale for the tiled run's agreement.
    BrainbowParams reseeded = s.params;
    reseeded.seed = seed + 100;
    auto other = run_brainbow_cpu(*s.channel, reseeded);
    ASSERT_TRUE(other.ok());
    const LabelVolume other_ids = compact_ids(*other);
    const double reseeded_agreement = reference::weighted_matched_iou(other_ids, whole_ids);
    std::printf("[tiled-brainbow] seed %u whole run: %zu components (truth %zu), IoU vs truth mean %.3f; "
                "another seed's whole run vs this one: mean %.3f, voxel-weighted %.3f\n",
                seed, whole_truth.label_count, whole_truth.truth_count, whole_truth.mean_iou,
                reference::match_to_truth(other_ids, whole_ids).mean_iou, reseeded_agreement);
    for (const int halo : {1, 2, 4, 8}) {  // 16 in the bench
      auto tiled = tiled_brainbow_cpu(s.channel, s.params, tiles_of(32, halo));
      ASSERT_TRUE(tiled.ok()) << tiled.error().message;
      const LabelVolume ids = dense_of(*tiled->labels, s.channel->spacing_um());
      const auto vs_whole = reference::match_to_truth(ids, whole_ids);  // the whole run's components as truth
      const auto vs_truth = reference::match_to_truth(ids, s.rendered.truth);
      const double weighted = reference::weighted_matched_iou(ids, whole_ids);
      const double count_ratio = double(tiled->table.count()) / double(vs_whole.truth_count);
      std::printf("[tiled-brainbow] seed %u halo %2d: %zu tiles, %zu components (whole %zu), matched IoU vs whole "
                  "mean %.3f voxel-weighted %.3f, vs truth mean %.3f (whole %.3f), %zu merges\n",
                  seed, halo, tiled->tiles, tiled->table.count(), vs_whole.truth_count, vs_whole.mean_iou, weighted,
                  vs_truth.mean_iou, whole_truth.mean_iou, tiled->merges);
      EXPECT_EQ(tiled->tiles, 18u);
      EXPECT_GT(tiled->merges, 0u) << "cells cut by tile faces are stitched";
      if (halo >= 2) {
        // Issue #8's bounds: the count within 10 % and matched IoU ≥ 0.8 against the cells; against
        // the whole run the tiles agree about as well as the whole run with another seed does.
        EXPECT_NEAR(count_ratio, 1.0, 0.1) << "halo " << halo;
        EXPECT_GE(vs_truth.mean_iou, 0.8) << "halo " << halo;
        EXPECT_GE(vs_truth.mean_iou, whole_truth.mean_iou - 0.03) << "halo " << halo;
        EXPECT_GE(weighted, reseeded_agreement - 0.05) << "halo " << halo;
        EXPECT_GE(weighted, 0.75) << "halo " << halo;
      }
    }
  }
}

TEST(TiledBrainbow, ASeedReproducesTheRunAndTheTableDescribesTheIds) {
  const Scene s = touching_cells(5);
  auto a = tiled_brainbow_cpu(s.channel, s.params, tiles_of(32, 8));
  auto b = tiled_brainbow_cpu(s.channel, s.params, tiles_of(32, 8));
  ASSERT_TRUE(a.ok() && b.ok());
  const LabelVolume ids = dense_of(*a->labels, s.channel->spacing_um());
  EXPECT_EQ(ids.ids, dense_of(*b->labels, s.channel->spacing_um()).ids);
  // IDs 1..K, each with the statistics analyze_components finds in the stitched volume.
  auto expected = analyze_components(ids, s.channel.get());
  ASSERT_TRUE(expected.ok());
  ASSERT_EQ(a->table.count(), expected->count());
  EXPECT_EQ(a->table.foreground_voxels, expected->foreground_voxels);
  for (std::size_t i = 0; i < expected->count(); ++i) {
    const ComponentStats& got = a->table.components[i];
    const ComponentStats& want = expected->components[i];
    EXPECT_EQ(got.id, static_cast<std::uint32_t>(i + 1));
    EXPECT_EQ(got.id, want.id);
    EXPECT_EQ(got.voxels, want.voxels);
    EXPECT_TRUE(glm::all(glm::equal(got.bbox_min, want.bbox_min)) && glm::all(glm::equal(got.bbox_max, want.bbox_max)));
    EXPECT_NEAR(got.centroid_um.x, want.centroid_um.x, 1e-9);
    EXPECT_NEAR(got.centroid_um.z, want.centroid_um.z, 1e-9);
    EXPECT_NEAR(got.mean_intensity, want.mean_intensity, 1e-9);
    EXPECT_EQ(got.max_intensity, want.max_intensity);
    EXPECT_DOUBLE_EQ(got.volume_um3, want.volume_um3);
  }
  // Every component has a colour, and touching ones differ where the palette allows.
  EXPECT_EQ(a->colors.entries.size(), a->table.count());
  std::size_t same = 0, pairs = 0;
  for (auto [x, y] : adjacent_ids(ids)) {
    ++pairs;
    same += a->colors.color_of(x) == a->colors.color_of(y) ? 1 : 0;
  }
  EXPECT_GT(pairs, 100u);
  EXPECT_EQ(same, 0u);
  // The foreground is exactly Brainbow's.
  auto foreground = threshold_mask(*s.channel, s.params.foreground_threshold);
  ASSERT_TRUE(foreground.ok());
  for (std::size_t i = 0; i < ids.ids.size(); ++i) ASSERT_EQ(ids.ids[i] != 0, foreground->ids[i] != 0) << i;
}

// A channel "on disk" with its open-time range grid; the boxes read are recorded.
class RecordingSource final : public core::VoxelSource {
 public:
  explicit RecordingSource(std::shared_ptr<const core::Volume> v) : v_(std::move(v)) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    {
      std::lock_guard lock(mutex_);
      boxes_.emplace_back(origin, origin + size);
    }
    return v_->read_box(origin, size, out);
  }
  std::vector<std::pair<glm::ivec3, glm::ivec3>> boxes() const {
    std::lock_guard lock(mutex_);
    return boxes_;
  }

 private:
  std::shared_ptr<const core::Volume> v_;
  mutable std::mutex mutex_;
  mutable std::vector<std::pair<glm::ivec3, glm::ivec3>> boxes_;
};

std::shared_ptr<const core::Volume> streamed_copy(std::shared_ptr<const core::Volume> dense,
                                                  std::shared_ptr<RecordingSource>& recorder) {
  auto grid = std::make_shared<core::ValueRangeGrid>(dense->dims(), dense->type());
  grid->merge_box({0, 0, 0}, dense->dims(), dense->bytes());
  recorder = std::make_shared<RecordingSource>(dense);
  auto source = std::make_shared<core::SurveyedSource>(recorder, glm::ivec3(dense->dims().x, dense->dims().y, 1), grid);
  auto out = std::make_shared<core::Volume>(core::Volume::streamed(dense->dims(), dense->type(), dense->spacing_um(), source));
  out->set_range(dense->min_value(), dense->max_value());
  return out;
}

TEST(TiledBrainbow, TilesBelowTheThresholdAreNeverReadAndStreamedEqualsInMemory) {
  // Cells in the low part only (z < 40): of 320 voxels in z, the tiles from z 64 on hold nothing.
  auto scene = reference::make_touching_cells({96, 64, 40}, 8, 5, 2, 9);
  scene.noise_amplitude = 0.04;
  const auto cells = reference::render_cells(scene);
  core::Volume tall({96, 64, 320}, core::DataType::kU8, scene.spacing_um);
  std::copy(cells.volume.bytes().begin(), cells.volume.bytes().end(), tall.bytes().begin());
  tall.compute_range();
  const auto dense = std::make_shared<const core::Volume>(std::move(tall));
  std::shared_ptr<RecordingSource> recorder;
  const auto streamed = streamed_copy(dense, recorder);
  BrainbowParams params;
  params.seed = 9;
  params.passes = reference::cell_scene_passes();
  auto from_disk = tiled_brainbow_cpu(streamed, params, tiles_of(32, 8));
  ASSERT_TRUE(from_disk.ok()) << from_disk.error().message;
  auto in_memory = tiled_brainbow_cpu(dense, params, tiles_of(32, 8));
  ASSERT_TRUE(in_memory.ok()) << in_memory.error().message;
  EXPECT_EQ(dense_of(*from_disk->labels, {1, 1, 1}).ids, dense_of(*in_memory->labels, {1, 1, 1}).ids);
  EXPECT_EQ(from_disk->tiles_skipped, in_memory->tiles_skipped);
  const auto boxes = recorder->boxes();
  std::printf("[tiled-brainbow] %zu tiles read, %zu skipped, %zu of %zu voxels read\n", from_disk->tiles,
              from_disk->tiles_skipped, from_disk->voxels_read, dense->voxel_count());
  EXPECT_EQ(boxes.size(), from_disk->tiles);
  EXPECT_EQ(from_disk->tiles + from_disk->tiles_skipped, 3u * 2u * 10u);
  EXPECT_GE(from_disk->tiles_skipped, 3u * 2u * 8u) << "the tile layers from z 64 on";
  for (const auto& [lo, hi] : boxes) EXPECT_LE(lo.z, 40) << "a tile box from z " << lo.z << " was read";
  EXPECT_LT(from_disk->voxels_read, dense->voxel_count() / 2);
  EXPECT_GT(from_disk->table.count(), 60u);
}

TEST(TiledBrainbow, BoundsBadOptionsOrderAndCancellingAreClearErrors) {
  const Scene s = touching_cells(3);
  // Options.
  for (const auto& bad : {tiles_of(0, 8), tiles_of(48, 8), tiles_of(32, 0), tiles_of(32, 33)}) {
    auto r = tiled_brainbow_cpu(s.channel, s.params, bad);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument) << r.error().message;
  }
  BrainbowParams no_passes = s.params;
  no_passes.passes.clear();
  EXPECT_EQ(tiled_brainbow_cpu(s.channel, no_passes).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(tiled_brainbow_cpu(nullptr, s.params).error().code, core::ErrorCode::kInvalidArgument);
  // Nothing above the threshold: nothing to label, nothing read.
  auto dark = std::make_shared<const core::Volume>(core::Volume({64, 64, 32}, core::DataType::kU16));
  auto none = tiled_brainbow_cpu(dark, s.params);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, core::ErrorCode::kNotFound);
  // Bounds.
  TiledBrainbowOptions tight = tiles_of(32, 8);
  tight.max_bookkeeping_bytes = 64 * 1024;
  auto over = tiled_brainbow_cpu(s.channel, s.params, tight);
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(over.error().message.find("MiB of bookkeeping"), std::string::npos) << over.error().message;
  tight = tiles_of(32, 8);
  tight.max_label_bytes = 200 * 1024;  // three bricks
  over = tiled_brainbow_cpu(s.channel, s.params, tight);
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(over.error().message.find("32³ bricks"), std::string::npos) << over.error().message;
  // Cancelling, at once and after a few tiles.
  for (const int allowed : {0, 40}) {
    int calls = 0;
    auto cancelled = tiled_brainbow_cpu(s.channel, s.params, tiles_of(32, 8), [&](double) { return calls++ < allowed; });
    ASSERT_FALSE(cancelled.ok());
    EXPECT_EQ(cancelled.error().code, core::ErrorCode::kCancelled);
  }
  // Tiles go back in the order they were given; finish() needs them all.
  auto engine = TiledBrainbow::create(s.channel, s.params, tiles_of(32, 8));
  ASSERT_TRUE(engine.ok());
  auto first = (*engine)->next_tile();
  auto second = (*engine)->next_tile();
  ASSERT_TRUE(first && second);
  auto read = (*engine)->read_tile(*second);
  ASSERT_TRUE(read.ok());
  LabelVolume ids(second->size(), {1, 1, 1});
  EXPECT_EQ((*engine)->add(*read, ids).error().code, core::ErrorCode::kInvalidArgument);
  auto read_first = (*engine)->read_tile(*first);
  ASSERT_TRUE(read_first.ok());
  EXPECT_EQ((*engine)->add(*read_first, ids).error().code, core::ErrorCode::kInvalidArgument) << "IDs of another box";
  EXPECT_EQ((*engine)->finish().error().code, core::ErrorCode::kInternal);
}

// A labeller that knows the truth (`id_at` per voxel) labels every tile alike, so what is tested
// is the stitching alone. A diagonal sheet through a tile edge and a diagonal rod through a tile
// corner lie only in the cores of two diagonal tiles: their face neighbours hold no foreground
// (never read), so only the edge's or the corner's slab can join the two halves. Two rods that
// pass the corner apart stay two.
TEST(TiledBrainbow, TilesMeetingOnlyAtAnEdgeOrACornerAreStitched) {
  struct Case {
    const char* name;
    glm::ivec3 dims;
    std::function<std::uint32_t(glm::ivec3)> id_at;  // 0 = background
    std::size_t components;
    std::size_t skipped;
  };
  const auto sheet = [](glm::ivec3 v) { return v.x == v.y && v.z >= 4 && v.z < 28 ? 1u : 0u; };
  const auto rod = [](glm::ivec3 v) { return v.x == v.y && v.y == v.z && v.x >= 12 && v.x < 52 ? 1u : 0u; };
  const auto two_rods = [](glm::ivec3 v) {
    if (v.x != v.y || v.y != v.z) return 0u;
    return v.x >= 12 && v.x < 31 ? 1u : v.x >= 33 && v.x < 52 ? 2u : 0u;
  };
  for (const Case& c : {Case{"sheet through an edge", {64, 64, 32}, sheet, 1, 2},
                        Case{"rod through a corner", {64, 64, 64}, rod, 1, 6},
                        Case{"two rods apart at a corner", {64, 64, 64}, two_rods, 2, 6}}) {
    SCOPED_TRACE(c.name);
    core::Volume volume(c.dims, core::DataType::kU8);
    for (int z = 0; z < c.dims.z; ++z)
      for (int y = 0; y < c.dims.y; ++y)
        for (int x = 0; x < c.dims.x; ++x) {
          if (c.id_at({x, y, z}) != 0) volume.bytes()[(static_cast<std::size_t>(z) * c.dims.y + y) * c.dims.x + x] = std::byte{200};
        }
    volume.compute_range();
    BrainbowParams params;
    params.passes = reference::cell_scene_passes();
    auto engine = TiledBrainbow::create(std::make_shared<const core::Volume>(std::move(volume)), params, tiles_of(32, 4));
    ASSERT_TRUE(engine.ok()) << engine.error().message;
    while (auto tile = (*engine)->next_tile()) {
      auto input = (*engine)->read_tile(*tile);
      ASSERT_TRUE(input.ok()) << input.error().message;
      LabelVolume ids;
      if (!input->empty()) {
        const BrainbowTile& box = input->tile;
        ids = LabelVolume(box.size(), {1, 1, 1});
        std::size_t i = 0;
        for (int z = box.lo.z; z < box.hi.z; ++z)
          for (int y = box.lo.y; y < box.hi.y; ++y)
            for (int x = box.lo.x; x < box.hi.x; ++x) ids.ids[i++] = c.id_at({x, y, z});
      }
      ASSERT_TRUE((*engine)->add(*input, ids).ok());
    }
    auto result = (*engine)->finish();
    ASSERT_TRUE(result.ok()) << result.error().message;
    EXPECT_EQ(result->tiles_skipped, c.skipped) << "the diagonal tiles' face neighbours hold no foreground";
    EXPECT_EQ(result->table.count(), c.components);
    // Every voxel of one truth ID has one final ID, and two truth IDs never share one.
    const LabelVolume final_ids = dense_of(*result->labels, {1, 1, 1});
    std::map<std::uint32_t, std::uint32_t> final_of;
    for (int z = 0; z < c.dims.z; ++z)
      for (int y = 0; y < c.dims.y; ++y)
        for (int x = 0; x < c.dims.x; ++x) {
          const std::uint32_t truth = c.id_at({x, y, z});
          const std::uint32_t got = final_ids.ids[(static_cast<std::size_t>(z) * c.dims.y + y) * c.dims.x + x];
          ASSERT_EQ(truth == 0, got == 0);
          if (truth == 0) continue;
          auto [it, fresh] = final_of.try_emplace(truth, got);
          ASSERT_EQ(it->second, got) << "truth " << truth << " split at " << x << "," << y << "," << z;
        }
    EXPECT_EQ(final_of.size(), c.components);
  }
}

TEST(TiledBrainbow, TileCoreForABudget) {
  BrainbowParams cell;
  cell.passes = reference::cell_scene_passes();  // 36 B a voxel with the cell measure's gradient
  EXPECT_EQ(tile_core_for_budget(std::size_t{1} << 30, cell, 8, 128), 128);
  EXPECT_EQ(tile_core_for_budget(48 * 48 * 48 * 36, cell, 8), 32);
  EXPECT_EQ(tile_core_for_budget(48 * 48 * 48 * 36 - 1, cell, 8), 0);
  EXPECT_EQ(tile_core_for_budget(80 * 80 * 80 * 36, cell, 8), 64);
}

}  // namespace
}  // namespace fluocast::label
