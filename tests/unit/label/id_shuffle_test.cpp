#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <vector>

#include "label/id_shuffle.hpp"
#include "label/noise.hpp"

namespace fluocast::label {
namespace {

TEST(IdShuffle, EightCellExampleOfFigure54) {
  auto grid = ShuffleGrid::create({8, 1, 1});
  ASSERT_TRUE(grid.ok());
  std::vector<std::uint32_t> ids;
  for (int x = 0; x < 8; ++x) ids.push_back(grid->id_at({x, 0, 0}));
  // Reversed indices 0,4,2,6,1,5,3,7 subtracted from N = 8.
  EXPECT_EQ(ids, (std::vector<std::uint32_t>{8, 4, 6, 2, 7, 3, 5, 1}));
}

TEST(IdShuffle, ReverseBitsAndExtentBits) {
  EXPECT_EQ(reverse_bits(0b001, 3), 0b100u);
  EXPECT_EQ(reverse_bits(0b110, 3), 0b011u);
  EXPECT_EQ(reverse_bits(5, 0), 0u);
  EXPECT_EQ(bits_for_extent(1), 0);
  EXPECT_EQ(bits_for_extent(2), 1);
  EXPECT_EQ(bits_for_extent(5), 3);
  EXPECT_EQ(bits_for_extent(512), 9);
  EXPECT_EQ(bits_for_extent(513), 10);
}

TEST(IdShuffle, InterleavesMostSignificantBitsXThenYThenZ) {
  auto grid = ShuffleGrid::create({2, 2, 2});
  ASSERT_TRUE(grid.ok());
  // One bit per axis: I' = x y z (x most significant).
  EXPECT_EQ(grid->interleaved({1, 0, 0}), 0b100u);
  EXPECT_EQ(grid->interleaved({0, 1, 0}), 0b010u);
  EXPECT_EQ(grid->interleaved({0, 0, 1}), 0b001u);
  EXPECT_EQ(grid->id_at({0, 0, 0}), 8u);
  EXPECT_EQ(grid->id_at({1, 1, 1}), 1u);
}

TEST(IdShuffle, UniqueNonZeroAndInvertibleForNonPowerOfTwoSizes) {
  for (glm::ivec3 dims : {glm::ivec3{5, 3, 7}, glm::ivec3{1, 1, 1}, glm::ivec3{13, 1, 2}, glm::ivec3{17, 9, 4}}) {
    auto grid = ShuffleGrid::create(dims);
    ASSERT_TRUE(grid.ok());
    std::set<std::uint32_t> seen;
    for (int z = 0; z < dims.z; ++z)
      for (int y = 0; y < dims.y; ++y)
        for (int x = 0; x < dims.x; ++x) {
          const std::uint32_t id = grid->id_at({x, y, z});
          EXPECT_GE(id, 1u);
          EXPECT_LE(id, grid->id_count());
          EXPECT_TRUE(seen.insert(id).second) << "duplicate ID " << id;
          EXPECT_EQ(grid->origin_of(id), glm::ivec3(x, y, z));
        }
    EXPECT_EQ(seen.size(), static_cast<std::size_t>(dims.x) * dims.y * dims.z);
  }
}

TEST(IdShuffle, LargestIdsSitOnACoarseLattice) {
  // The 8 largest IDs of a 16³ grid are the corners of the 2×2×2 lattice with spacing 8.
  auto grid = ShuffleGrid::create({16, 16, 16});
  ASSERT_TRUE(grid.ok());
  const std::uint32_t n = grid->id_count();
  for (std::uint32_t id = n; id > n - 8; --id) {
    const glm::ivec3 o = grid->origin_of(id);
    EXPECT_EQ(o.x % 8, 0);
    EXPECT_EQ(o.y % 8, 0);
    EXPECT_EQ(o.z % 8, 0);
  }
}

TEST(IdShuffle, RejectsBadSizes) {
  EXPECT_EQ(ShuffleGrid::create({0, 4, 4}).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(ShuffleGrid::create({4, -1, 4}).error().code, core::ErrorCode::kInvalidArgument);
  // 2048 × 2048 × 512 pads to 2^31 IDs; bit 31 is the size-constraint mark, so 2^30 is the most.
  auto too_big = ShuffleGrid::create({2048, 2048, 512});
  ASSERT_FALSE(too_big.ok());
  EXPECT_EQ(too_big.error().code, core::ErrorCode::kResourceExhausted);
  EXPECT_TRUE(ShuffleGrid::create({2048, 2048, 256}).ok());
  EXPECT_TRUE(ShuffleGrid::create({1500, 1000, 200}).ok());
}

TEST(Noise, SeededUniformAndReproducible) {
  EXPECT_EQ(noise4(1, 2, 3, 4, 5), noise4(1, 2, 3, 4, 5));
  EXPECT_NE(noise4(1, 2, 3, 4, 5), noise4(1, 2, 3, 4, 6));
  EXPECT_NE(noise4(1, 2, 3, 4, 5), noise4(1, 2, 3, 5, 5));
  double sum = 0.0;
  int below_tenth = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const float v = noise4(i % 97, i / 97, 3, 11, 42);
    ASSERT_GE(v, 0.0f);
    ASSERT_LT(v, 1.0f);
    sum += v;
    below_tenth += v < 0.1f;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.01);
  EXPECT_NEAR(below_tenth / double(n), 0.1, 0.01);
}

}  // namespace
}  // namespace fluocast::label
