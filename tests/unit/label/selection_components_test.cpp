// Issue #9 p5: the components of a selection as RunSelectionComponents computes them
// (label/selection_components): a dense mask (channel in memory) and the same selection as a
// sparse mask over a streamed channel give the same table, the same ID at every voxel and the
// same colours; the sparse form keeps IDs only for the labelled 32³ bricks (render::HostLabelIds),
// answering box reads and occupancy exactly like the dense IDs; bad input and the bounds are
// clear errors.
#include <random>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "label/selection_components.hpp"
#include "render/host_label_ids.hpp"
#include "segment/sparse_mask.hpp"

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
  auto c = d.channel.as<std::uint16_t>();
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = static_cast<std::uint16_t>((i * 2654435761u) >> 20);
  d.channel.compute_range();
  auto m = d.mask.as<std::uint8_t>();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(0, dims.x), uy(0, dims.y), uz(0, 30), ur(1.0, 6.0);
  for (int n = 0; n < 30; ++n) {
    const glm::dvec3 centre(ux(rng), uy(rng), uz(rng));
    const double r = ur(rng);
    for (int z = std::max(0, int(centre.z - r - 2)); z < std::min(dims.z, int(centre.z + r + 2)); ++z)
      for (int y = std::max(0, int(centre.y - r - 2)); y < std::min(dims.y, int(centre.y + r + 2)); ++y)
        for (int x = std::max(0, int(centre.x - r - 2)); x < std::min(dims.x, int(centre.x + r + 2)); ++x) {
          const double dist = glm::length(glm::dvec3(x, y, z) - centre);
          auto& v = m[d.mask.index(x, y, z)];
          if (dist < r) v = 255;
          else if (dist < r + 1.0 && v == 0) v = 100;
        }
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
  EXPECT_TRUE((*ids)->any_label({39, 39, 31}, {40, 40, 33}));
  EXPECT_FALSE(builder.finish().ok()) << "finished once";
}

}  // namespace
}  // namespace fluocast::label
