// Issue #9 p5: components of a selection on a channel streamed from disk, computed brick by brick
// over its sparse mask with merges across brick borders (label/sparse_components), equal the
// in-memory engine's (connected_components + analyze_components of the whole volume): the same
// count, IDs, sizes, centroids, boxes and intensities, and the same label of every voxel; only the
// painted bricks of the channel are read; the bookkeeping bound and cancelling are clear errors.
#include <atomic>
#include <random>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "label/components.hpp"
#include "label/sparse_components.hpp"
#include "segment/sparse_mask.hpp"
#include "selection_scene.hpp"

namespace fluocast::label {
namespace {

// A channel "on disk": reads counted.
class CountingSource final : public core::VoxelSource {
 public:
  explicit CountingSource(const core::Volume& dense) : dense_(dense) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    voxels_ += static_cast<std::size_t>(size.x) * size.y * size.z;
    return dense_.read_box(origin, size, out);
  }
  std::size_t voxels() const { return voxels_; }

 private:
  const core::Volume& dense_;
  mutable std::atomic<std::size_t> voxels_{0};
};

struct Data {
  core::Volume channel;
  core::Volume mask;
};

// 100x70x80 (a 4x3x3 grid of 32³ bricks, partial at the far ends): 70 random balls (many cross
// brick borders, edges and corners and merge there), a rim of unselected (u < 0.5) voxels, a
// snake through many bricks, two voxels that touch only across a brick corner, and an empty
// middle layer of bricks.
Data make_data() {
  const glm::ivec3 dims{100, 70, 80};
  Data d{core::Volume(dims, core::DataType::kU16, {0.4, 0.4, 1.5}), core::Volume(dims, core::DataType::kU8, {0.4, 0.4, 1.5})};
  test::fill_hashed_channel(d.channel, 19);
  auto m = d.mask.as<std::uint8_t>();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(0, dims.x), uy(0, dims.y), low_z(0, 24), high_z(70, 79), ur(1.0, 5.5);
  for (int n = 0; n < 70; ++n) {
    // Balls in the first and last brick layers (z < 31, z >= 64): the middle layer stays empty.
    const glm::dvec3 centre(ux(rng), uy(rng), n % 2 == 0 ? low_z(rng) : high_z(rng));
    test::paint_ball_with_rim(d.mask, centre, ur(rng));
  }
  for (int x = 2; x < 98; ++x) m[d.mask.index(x, 60 - x / 4, 75 - x / 20)] = 200;  // the snake
  // Two voxels touching only across the corner of 8 bricks (26-connected, not 6-connected).
  for (int z = 26; z < 38; ++z)
    for (int y = 26; y < 38; ++y)
      for (int x = 26; x < 38; ++x) m[d.mask.index(x, y, z)] = 0;
  m[d.mask.index(31, 31, 31)] = 255;
  m[d.mask.index(32, 32, 32)] = 255;
  return d;
}

LabelVolume selected_of(const core::Volume& mask) {
  LabelVolume out(mask.dims(), mask.spacing_um());
  const auto m = mask.as<const std::uint8_t>();
  for (std::size_t i = 0; i < m.size(); ++i) out.ids[i] = m[i] >= 128 ? 1u : 0u;
  return out;
}

TEST(SparseComponents, EqualTheInMemoryEngineAcrossBrickBordersAndReadOnlyPaintedBricks) {
  const Data d = make_data();
  auto source = std::make_shared<CountingSource>(d.channel);
  core::Volume streamed = core::Volume::streamed(d.channel.dims(), d.channel.type(), d.channel.spacing_um(), source);
  streamed.set_range(d.channel.min_value(), d.channel.max_value());
  auto sparse = segment::sparse_from_dense(d.mask, d.channel);
  ASSERT_TRUE(sparse.ok()) << sparse.error().message;
  const std::size_t grid = static_cast<std::size_t>((*sparse)->brick_count());
  ASSERT_LE((*sparse)->allocated_bricks(), grid - 11) << "the middle layer holds one brick (the corner pair's)";

  for (const Connectivity connectivity : {Connectivity::k6, Connectivity::k26}) {
    SCOPED_TRACE(connectivity == Connectivity::k6 ? "6-connected" : "26-connected");
    auto labels = connected_components(selected_of(d.mask), connectivity);
    ASSERT_TRUE(labels.ok());
    auto expected = analyze_components(*labels, &d.channel);
    ASSERT_TRUE(expected.ok());

    const std::size_t read_before = source->voxels();
    LabelVolume assembled(d.mask.dims(), d.mask.spacing_um());
    SparseComponentOptions options;
    options.connectivity = connectivity;
    auto result = sparse_mask_components(**sparse, &streamed, options,
                                         [&](glm::ivec3 origin, std::span<const std::uint32_t> ids) {
                                           const glm::ivec3 end = glm::min(origin + segment::kSparseBrick, d.mask.dims());
                                           for (int z = origin.z; z < end.z; ++z)
                                             for (int y = origin.y; y < end.y; ++y)
                                               for (int x = origin.x; x < end.x; ++x) {
                                                 const glm::ivec3 l = glm::ivec3(x, y, z) - origin;
                                                 assembled.ids[assembled.index(x, y, z)] =
                                                     ids[(static_cast<std::size_t>(l.z) * segment::kSparseBrick + l.y) *
                                                             segment::kSparseBrick + l.x];
                                               }
                                         });
    ASSERT_TRUE(result.ok()) << result.error().message;
    const ComponentTable& table = result->table;
    std::printf("[sparse-components] %zu components (%zu pieces in %zu of %zu bricks), %ju foreground voxels, "
                "channel voxels read %zu of %zu, bookkeeping %zu B\n",
                table.count(), result->provisional, result->bricks, grid,
                static_cast<std::uintmax_t>(table.foreground_voxels), source->voxels() - read_before,
                d.channel.voxel_count(), result->peak_bytes);
    EXPECT_GT(table.count(), 10u);
    EXPECT_GT(result->provisional, table.count()) << "pieces were merged across brick borders";
    EXPECT_EQ(source->voxels() - read_before, result->channel_voxels_read);
    EXPECT_LE(result->channel_voxels_read, (*sparse)->allocated_bricks() * std::size_t{32 * 32 * 32})
        << "only the painted bricks are read";
    EXPECT_LT(result->channel_voxels_read, d.channel.voxel_count() * 3 / 4);
    EXPECT_EQ(assembled.ids, labels->ids) << "every voxel's label (same numbering)";
    ASSERT_EQ(table.count(), expected->count());
    EXPECT_EQ(table.foreground_voxels, expected->foreground_voxels);
    for (std::size_t k = 0; k < table.count(); ++k) {
      const ComponentStats& a = table.components[k];
      const ComponentStats& b = expected->components[k];
      EXPECT_EQ(a.id, b.id);
      EXPECT_EQ(a.voxels, b.voxels) << a.id;
      EXPECT_EQ(a.volume_um3, b.volume_um3) << a.id;
      EXPECT_EQ(a.centroid_um, b.centroid_um) << a.id;
      EXPECT_EQ(a.bbox_min, b.bbox_min) << a.id;
      EXPECT_EQ(a.bbox_max, b.bbox_max) << a.id;
      EXPECT_EQ(a.mean_intensity, b.mean_intensity) << a.id;
      EXPECT_EQ(a.min_intensity, b.min_intensity) << a.id;
      EXPECT_EQ(a.max_intensity, b.max_intensity) << a.id;
    }
    // The corner pair: one component when 26-connected, two when 6-connected.
    const std::uint32_t a = assembled.at(31, 31, 31), b = assembled.at(32, 32, 32);
    EXPECT_NE(a, 0u);
    EXPECT_EQ(a == b, connectivity == Connectivity::k26);
  }
}

TEST(SparseComponents, BoundsCancellingAndBadInputAreClearErrors) {
  const Data d = make_data();
  auto sparse = segment::sparse_from_dense(d.mask, d.channel);
  ASSERT_TRUE(sparse.ok());
  SparseComponentOptions tight;
  tight.max_bytes = 64 * 1024;
  auto over = sparse_mask_components(**sparse, &d.channel, tight);
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_NE(over.error().message.find("components of this selection"), std::string::npos) << over.error().message;

  SparseComponentOptions cancel;
  int calls = 0;
  cancel.progress = [&](std::size_t done, std::size_t) { return ++calls, done < 2; };
  auto cancelled = sparse_mask_components(**sparse, nullptr, cancel);
  ASSERT_FALSE(cancelled.ok());
  EXPECT_EQ(cancelled.error().code, core::ErrorCode::kCancelled);
  EXPECT_EQ(calls, 3);

  core::Volume other({10, 10, 10}, core::DataType::kU8);
  auto mismatch = sparse_mask_components(**sparse, &other);
  ASSERT_FALSE(mismatch.ok());
  EXPECT_EQ(mismatch.error().code, core::ErrorCode::kInvalidArgument);

  // No intensity: sizes and positions only; an empty selection has no components.
  auto plain = sparse_mask_components(**sparse, nullptr);
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->table.components.front().mean_intensity, 0.0);
  auto empty = sparse_mask_components(*(*sparse)->cleared(), &d.channel);
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty->table.count(), 0u);
  EXPECT_EQ(empty->channel_voxels_read, 0u);
}

}  // namespace
}  // namespace fluocast::label
