// Issue #9 p5: the components of a selection as RunSelectionComponents computes them
// (label/selection_components): a dense mask (channel in memory) and the same selection as a
// sparse mask over a streamed channel give the same table, the same ID at every voxel and the
// same colours; the sparse form keeps IDs only for the labelled 32³ bricks (render::HostLabelIds),
// answering box reads and occupancy exactly like the dense IDs; bad input and the bounds are
// clear errors. Brainbow on a streamed channel gives the components of its foreground
// (threshold_components), equal to those of the foreground held whole, without reading the bricks
// the open-time range grid shows empty.
#include <atomic>
#include <cmath>
#include <random>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/value_range_grid.hpp"
#include "label/selection_components.hpp"
#include "render/host_label_ids.hpp"
#include "segment/sparse_mask.hpp"
#include "selection_scene.hpp"

namespace fluocast::label {
namespace {

struct Data {
  core::Volume channel;
  core::Volume mask;
};

// 90x50x70 (3x2x3 bricks, partial at the far ends): random balls, some across brick borders,
// with an unselected rim (value 100 < 128) and a line touching only diagonally.
Data make_data() {
  const glm::ivec3 dims{90, 50, 70};
  Data d{core::Volume(dims, core::DataType::kU16, {0.5, 0.5, 2.0}), core::Volume(dims, core::DataType::kU8, {0.5, 0.5, 2.0})};
  test::fill_hashed_channel(d.channel, 20);
  auto m = d.mask.as<std::uint8_t>();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(0, dims.x), uy(0, dims.y), uz(0, 30), ur(1.0, 6.0);
  for (int n = 0; n < 30; ++n) {
    const glm::dvec3 centre(ux(rng), uy(rng), uz(rng));
    test::paint_ball_with_rim(d.mask, centre, ur(rng));
  }
  for (int i = 0; i < 20; ++i) m[d.mask.index(60 + i, 40 - i / 2, 66 - i)] = 255;  // the far brick layer
  return d;
}

core::Volume streamed_copy(const core::Volume& dense) {
  class Source final : public core::VoxelSource {
   public:
    explicit Source(const core::Volume& v) : v_(v) {}
    core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
      return v_.read_box(origin, size, out);
    }

   private:
    const core::Volume& v_;
  };
  core::Volume out = core::Volume::streamed(dense.dims(), dense.type(), dense.spacing_um(), std::make_shared<Source>(dense));
  out.set_range(dense.min_value(), dense.max_value());
  return out;
}

TEST(SelectionComponents, DenseAndSparseSelectionsGiveTheSameTableIdsAndColours) {
  const Data d = make_data();
  const core::Volume streamed = streamed_copy(d.channel);
  auto sparse_mask = segment::sparse_from_dense(d.mask, d.channel);
  ASSERT_TRUE(sparse_mask.ok()) << sparse_mask.error().message;
  const auto sparse_volume = segment::sparse_mask_volume(*sparse_mask);

  for (const Connectivity connectivity : {Connectivity::k6, Connectivity::k26}) {
    SCOPED_TRACE(connectivity == Connectivity::k6 ? "6-connected" : "26-connected");
    SelectionComponentOptions options;
    options.connectivity = connectivity;
    auto dense = selection_components(d.mask, &d.channel, options);
    ASSERT_TRUE(dense.ok()) << dense.error().message;
    auto sparse = selection_components(*sparse_volume, &streamed, options);
    ASSERT_TRUE(sparse.ok()) << sparse.error().message;
    ASSERT_TRUE(dense->dense && !dense->sparse);
    ASSERT_TRUE(sparse->sparse && !sparse->dense);
    ASSERT_GT(dense->table.count(), 10u);
    ASSERT_EQ(sparse->table.count(), dense->table.count());
    EXPECT_EQ(sparse->table.foreground_voxels, dense->table.foreground_voxels);
    for (std::size_t i = 0; i < dense->table.count(); ++i) {
      const ComponentStats& a = dense->table.components[i];
      const ComponentStats& b = sparse->table.components[i];
      EXPECT_EQ(a.id, b.id);
      EXPECT_EQ(a.voxels, b.voxels);
      EXPECT_EQ(a.bbox_min, b.bbox_min);
      EXPECT_EQ(a.bbox_max, b.bbox_max);
      EXPECT_EQ(a.mean_intensity, b.mean_intensity);
      EXPECT_EQ(a.max_intensity, b.max_intensity);
    }
    EXPECT_EQ(sparse->lookup, dense->lookup) << "a component's colour does not depend on the form";
    ASSERT_EQ(dense->lookup.size(), dense->table.count() + 1);

    // Every voxel's ID, and box reads / occupancy on boxes not aligned to the 32³ bricks.
    const render::HostLabelIds& ids = *sparse->sparse;
    const LabelVolume& whole = *dense->dense;
    std::size_t differing = 0;
    for (int z = 0; z < whole.dims.z; ++z)
      for (int y = 0; y < whole.dims.y; ++y)
        for (int x = 0; x < whole.dims.x; ++x) differing += ids.at({x, y, z}) != whole.at(x, y, z) ? 1 : 0;
    EXPECT_EQ(differing, 0u);
    auto dense_ids = render::HostLabelIds::dense(std::shared_ptr<const std::vector<std::uint32_t>>(dense->dense, &dense->dense->ids),
                                                 whole.dims);
    ASSERT_TRUE(dense_ids.ok());
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> lo(-8, 80), extent(1, 45);
    for (int n = 0; n < 60; ++n) {
      const glm::ivec3 a(lo(rng), lo(rng) / 2, lo(rng)), size(extent(rng), extent(rng), extent(rng));
      std::vector<std::uint32_t> from_sparse(static_cast<std::size_t>(size.x) * size.y * size.z, 7u);
      std::vector<std::uint32_t> from_dense(from_sparse.size(), 9u);
      ids.read_box(a, size, from_sparse);
      (*dense_ids)->read_box(a, size, from_dense);
      ASSERT_EQ(from_sparse, from_dense) << "box at " << a.x << "," << a.y << "," << a.z;
      EXPECT_EQ(ids.any_label(a, a + size), (*dense_ids)->any_label(a, a + size));
    }
    EXPECT_LT(ids.brick_count(), 18u) << "bricks without labels are not kept";
    // 2 B per voxel of a labelled brick plus its palette and the brick table.
    EXPECT_LT(ids.host_bytes(), ids.brick_count() * (32 * 32 * 32 * 2 + 4096) + 18 * 4 + 1);
    std::printf("[selection-components] %s: %zu components, sparse IDs %zu of 18 bricks, %zu B (dense %zu B)\n",
                connectivity == Connectivity::k6 ? "6" : "26", dense->table.count(), ids.brick_count(),
                ids.host_bytes(), (*dense_ids)->host_bytes());
  }
}

TEST(SelectionComponents, BadInputBoundsAndCancellingAreClearErrors) {
  const Data d = make_data();
  const core::Volume streamed = streamed_copy(d.channel);
  auto sparse_mask = segment::sparse_from_dense(d.mask, d.channel);
  ASSERT_TRUE(sparse_mask.ok());
  const auto sparse_volume = segment::sparse_mask_volume(*sparse_mask);

  // Empty selections, dense and sparse.
  core::Volume empty(d.mask.dims(), core::DataType::kU8, d.mask.spacing_um());
  auto none = selection_components(empty, &d.channel);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, core::ErrorCode::kNotFound);
  EXPECT_NE(none.error().message.find("no selection"), std::string::npos) << none.error().message;
  auto none_sparse = selection_components(*segment::sparse_mask_volume((*sparse_mask)->cleared()), &streamed);
  ASSERT_FALSE(none_sparse.ok());
  EXPECT_EQ(none_sparse.error().code, core::ErrorCode::kNotFound);
  // Unselected rim only (values below 128): empty too.
  core::Volume rim(d.mask.dims(), core::DataType::kU8, d.mask.spacing_um());
  rim.as<std::uint8_t>()[100] = 127;
  EXPECT_EQ(selection_components(rim, nullptr).error().code, core::ErrorCode::kNotFound);

  // Other dims, not a u8 mask, a whole mask over a streamed channel.
  core::Volume small({8, 8, 8}, core::DataType::kU16, {1, 1, 1});
  EXPECT_EQ(selection_components(d.mask, &small).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(selection_components(d.channel, &d.channel).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(selection_components(d.mask, &streamed).error().code, core::ErrorCode::kUnsupported);

  // Bounds: the overlay's IDs, then the brick-wise bookkeeping.
  SelectionComponentOptions tight;
  tight.max_label_bytes = 100 * 1024;
  auto over = selection_components(*sparse_volume, &streamed, tight);
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(over.error().message.find("on the host"), std::string::npos) << over.error().message;
  tight = {};
  tight.max_bookkeeping_bytes = 16 * 1024;
  over = selection_components(*sparse_volume, &streamed, tight);
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(over.error().message.find("bookkeeping"), std::string::npos) << over.error().message;

  // Cancelling, both forms.
  SelectionComponentOptions cancel;
  int calls = 0;
  cancel.progress = [&calls](double) { return ++calls < 2; };
  EXPECT_EQ(selection_components(*sparse_volume, &streamed, cancel).error().code, core::ErrorCode::kCancelled);
  calls = 0;
  EXPECT_EQ(selection_components(d.mask, &d.channel, cancel).error().code, core::ErrorCode::kCancelled);
}

TEST(HostLabelIds, RefusesIdsOfTheWrongSizeAndBricksOffTheGrid) {
  EXPECT_FALSE(render::HostLabelIds::dense(std::make_shared<const std::vector<std::uint32_t>>(10, 1u), {3, 3, 1}).ok());
  EXPECT_FALSE(render::HostLabelIds::dense(nullptr, {1, 1, 1}).ok());
  const std::vector<std::uint32_t> brick(32 * 32 * 32, 4u);
  {
    render::SparseLabelIdsBuilder builder({40, 40, 40}, 1 << 20);
    builder.add_brick({32, 0, 0}, brick);
    builder.add_brick({32, 0, 0}, brick);  // twice
    auto ids = builder.finish();
    ASSERT_FALSE(ids.ok());
    EXPECT_EQ(ids.error().code, core::ErrorCode::kInvalidArgument);
  }
  for (const glm::ivec3 origin : {glm::ivec3(16, 0, 0), glm::ivec3(64, 0, 0), glm::ivec3(0, -32, 0)}) {
    render::SparseLabelIdsBuilder builder({40, 40, 40}, 1 << 20);
    builder.add_brick(origin, brick);
    EXPECT_FALSE(builder.finish().ok()) << origin.x << "," << origin.y << "," << origin.z;
  }
  {
    render::SparseLabelIdsBuilder builder({40, 40, 40}, 1 << 20);
    builder.add_brick({0, 0, 0}, std::span<const std::uint32_t>(brick).first(100));  // not a whole brick
    EXPECT_FALSE(builder.finish().ok());
  }
  render::SparseLabelIdsBuilder builder({40, 40, 40}, 1 << 20);
  builder.add_brick({0, 0, 0}, std::vector<std::uint32_t>(brick.size(), 0u));  // nothing to keep
  builder.add_brick({0, 0, 32}, brick);
  auto ids = builder.finish();
  ASSERT_TRUE(ids.ok());
  EXPECT_EQ((*ids)->brick_count(), 1u);
  EXPECT_EQ((*ids)->at({5, 5, 35}), 4u);
  EXPECT_EQ((*ids)->at({5, 5, 5}), 0u);
  EXPECT_FALSE((*ids)->any_label({0, 0, 0}, {40, 40, 32}));
  EXPECT_TRUE((*ids)->any_label({31, 31, 31}, {33, 33, 33}));
  EXPECT_FALSE((*ids)->any_label({32, 0, 32}, {40, 40, 40})) << "the brick beside it holds nothing";
  EXPECT_FALSE(builder.finish().ok()) << "finished once";
}

// A streamed channel as a reader leaves it: its source wrapped with the open-time range grid.
core::Volume surveyed_copy(const core::Volume& dense, std::atomic<std::size_t>& voxels_read) {
  class Source final : public core::VoxelSource {
   public:
    Source(const core::Volume& v, std::atomic<std::size_t>& read) : v_(v), read_(read) {}
    core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
      read_ += static_cast<std::size_t>(size.x) * size.y * size.z;
      return v_.read_box(origin, size, out);
    }

   private:
    const core::Volume& v_;
    std::atomic<std::size_t>& read_;
  };
  auto grid = std::make_shared<core::ValueRangeGrid>(dense.dims(), dense.type());
  grid->merge_box({0, 0, 0}, dense.dims(), dense.bytes());
  auto source = std::make_shared<core::SurveyedSource>(std::make_shared<Source>(dense, voxels_read),
                                                      glm::ivec3(dense.dims().x, dense.dims().y, 1), grid);
  core::Volume out = core::Volume::streamed(dense.dims(), dense.type(), dense.spacing_um(), source);
  out.set_range(dense.min_value(), dense.max_value());
  return out;
}

TEST(ThresholdComponents, OfAStreamedChannelEqualTheComponentsOfItsForegroundHeldWhole) {
  // Bright balls over a dim background in the low half only: the far bricks hold nothing.
  const glm::ivec3 dims{90, 70, 80};
  core::Volume channel(dims, core::DataType::kU16, {0.5, 0.5, 2.0});
  auto v = channel.as<std::uint16_t>();
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<std::uint16_t>(100 + (i * 2654435761u) % 200);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> ux(0, dims.x), uy(0, dims.y), uz(0, 36), ur(1.5, 6.0);
  for (int n = 0; n < 25; ++n) {
    const glm::dvec3 c(ux(rng), uy(rng), uz(rng));
    const double r = ur(rng);
    for (int z = std::max(0, int(c.z - r)); z < std::min(dims.z, int(c.z + r + 1)); ++z)
      for (int y = std::max(0, int(c.y - r)); y < std::min(dims.y, int(c.y + r + 1)); ++y)
        for (int x = std::max(0, int(c.x - r)); x < std::min(dims.x, int(c.x + r + 1)); ++x)
          if (glm::length(glm::dvec3(x, y, z) - c) < r) v[channel.index(x, y, z)] = static_cast<std::uint16_t>(3000 + n * 10);
  }
  channel.compute_range();
  std::atomic<std::size_t> read{0};
  const core::Volume streamed = surveyed_copy(channel, read);
  constexpr float kThreshold = 0.3f;

  auto foreground = threshold_mask(channel, kThreshold);  // what Brainbow labels
  ASSERT_TRUE(foreground.ok());
  auto labels = connected_components(*foreground, Connectivity::k26);
  ASSERT_TRUE(labels.ok());
  auto expected = analyze_components(*labels, &channel);
  ASSERT_TRUE(expected.ok());

  ThresholdComponentOptions options;
  options.max_read_bytes = 90 * 32 * 32 * 2;  // one brick row per read: several reads per layer
  auto got = threshold_components(streamed, kThreshold, options);
  ASSERT_TRUE(got.ok()) << got.error().message;
  ASSERT_TRUE(got->sparse);
  ASSERT_GT(expected->count(), 5u);
  ASSERT_EQ(got->table.count(), expected->count());
  EXPECT_EQ(got->table.foreground_voxels, expected->foreground_voxels);
  for (std::size_t i = 0; i < expected->count(); ++i) {
    EXPECT_EQ(got->table.components[i].id, expected->components[i].id);
    EXPECT_EQ(got->table.components[i].voxels, expected->components[i].voxels);
    EXPECT_EQ(got->table.components[i].mean_intensity, expected->components[i].mean_intensity);
  }
  std::size_t differing = 0;
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) differing += got->sparse->at({x, y, z}) != labels->at(x, y, z) ? 1 : 0;
  EXPECT_EQ(differing, 0u);
  // The far brick layers (z >= 64 surely, beyond the balls) are never read for the threshold.
  const std::size_t total = static_cast<std::size_t>(dims.x) * dims.y * dims.z;
  std::printf("[threshold-components] %zu components, %zu of %zu voxels read for the threshold, %zu bricks skipped\n",
              got->table.count(), got->threshold_voxels_read, total, got->bricks_skipped);
  EXPECT_GE(got->bricks_skipped, 9u);
  EXPECT_LT(got->threshold_voxels_read, total);
  EXPECT_LT(read.load(), 2 * total) << "the foreground pass plus the foreground bricks' intensities";

  // Bad thresholds, nothing above it, and the mask bound.
  EXPECT_EQ(threshold_components(streamed, 1.5f).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(threshold_components(streamed, std::nanf("")).error().code, core::ErrorCode::kInvalidArgument);
  core::Volume dark(dims, core::DataType::kU16, channel.spacing_um());  // all zero: nothing reaches any threshold
  std::atomic<std::size_t> dark_read{0};
  auto nothing = threshold_components(surveyed_copy(dark, dark_read), kThreshold);
  ASSERT_FALSE(nothing.ok());
  EXPECT_EQ(dark_read.load(), 0u) << "the range grid shows every brick empty";
  EXPECT_EQ(nothing.error().code, core::ErrorCode::kNotFound) << nothing.error().message;
  ThresholdComponentOptions tight;
  tight.max_mask_bytes = 64 * 1024;
  auto over = threshold_components(streamed, kThreshold, tight);
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(over.error().message.find("raise the threshold"), std::string::npos) << over.error().message;
  ThresholdComponentOptions cancel;
  cancel.progress = [](double) { return false; };
  EXPECT_EQ(threshold_components(streamed, kThreshold, cancel).error().code, core::ErrorCode::kCancelled);
}

}  // namespace
}  // namespace fluocast::label
