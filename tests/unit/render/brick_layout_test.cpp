// Brick layout (issue #9): bricks tile the volume, aprons stay inside it, core sizes respect the
// texture limit and budget, and the front-to-back order never draws an occluded brick first.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include <glm/geometric.hpp>

#include "render/brick_layout.hpp"

namespace fluocast::render {
namespace {

TEST(BrickLayout, BricksTileTheVolumeWithAprons) {
  const glm::ivec3 dims(70, 33, 16);
  const BrickLayout layout = make_brick_layout(dims, 16);
  EXPECT_EQ(layout.grid, glm::ivec3(5, 3, 1));
  ASSERT_EQ(layout.bricks.size(), 15u);
  std::size_t owned = 0;
  for (const Brick& b : layout.bricks) {
    const glm::ivec3 s = b.core_hi - b.core_lo;
    owned += static_cast<std::size_t>(s.x) * s.y * s.z;
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(b.tex_lo[a], std::max(0, b.core_lo[a] - kBrickApron));
      EXPECT_EQ(b.tex_hi[a], std::min(dims[a], b.core_hi[a] + kBrickApron));
    }
  }
  EXPECT_EQ(owned, static_cast<std::size_t>(70) * 33 * 16);
  EXPECT_EQ(layout.bricks.back().core_hi, dims);
}

TEST(BrickLayout, CoreSizeFollowsLimitAndBudget) {
  // No budget: the largest power of two whose texture (core + aprons) fits the limit.
  EXPECT_EQ(choose_brick_core({4096, 4096, 256}, 2, 2048, 0, 0), 1024);
  // A 1 MiB budget allows bricks of at most 256 KiB: 36^3 * 2 bytes fits, 68^3 * 2 does not.
  EXPECT_EQ(choose_brick_core({128, 128, 64}, 2, 2048, std::size_t{1} << 20, 0), 32);
  EXPECT_EQ(choose_brick_core({128, 128, 64}, 2, 2048, 0, 8), 8);
  EXPECT_TRUE(needs_bricking({4096, 16, 16}, 1, 1, 2048, 0));
  EXPECT_FALSE(needs_bricking({256, 256, 64}, 2, 1, 2048, 0));
  EXPECT_TRUE(needs_bricking({256, 256, 64}, 2, 2, 2048, std::size_t{15} << 20));
}

// A brick A must come before B whenever some ray from the eye meets A first: checked for
// neighbours on every axis (the only pairs whose order matters for adjacent convex cells).
void expect_visibility_order(const BrickLayout& layout, bool perspective, glm::vec3 eye, glm::vec3 forward) {
  std::vector<int> order(layout.bricks.size());
  std::iota(order.begin(), order.end(), 0);
  sort_front_to_back(layout, perspective, eye, forward, order);
  std::vector<int> rank(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) rank[static_cast<std::size_t>(order[i])] = static_cast<int>(i);
  const auto at = [&](glm::ivec3 g) { return (g.z * layout.grid.y + g.y) * layout.grid.x + g.x; };
  for (const Brick& b : layout.bricks) {
    for (int a = 0; a < 3; ++a) {
      glm::ivec3 n = b.index;
      ++n[a];
      if (n[a] >= layout.grid[a]) continue;
      const Brick& next = layout.bricks[static_cast<std::size_t>(at(n))];
      const float face = static_cast<float>(b.core_hi[a]);
      // Which side of the shared face the viewer is on decides which brick is in front.
      const bool lower_first = perspective ? eye[a] < face : forward[a] > 0.0f;
      if (!perspective && forward[a] == 0.0f) continue;
      const int front = lower_first ? at(b.index) : at(n), back = lower_first ? at(n) : at(b.index);
      EXPECT_LT(rank[static_cast<std::size_t>(front)], rank[static_cast<std::size_t>(back)])
          << "axis " << a << " at " << b.index.x << "," << b.index.y << "," << b.index.z << " (next " << next.index.x << ")";
    }
  }
}

TEST(BrickLayout, FrontToBackOrder) {
  const BrickLayout layout = make_brick_layout({64, 48, 40}, 16);
  expect_visibility_order(layout, false, {}, glm::normalize(glm::vec3(0.3f, -0.5f, 0.8f)));
  expect_visibility_order(layout, false, {}, glm::vec3(0.0f, 0.0f, -1.0f));
  expect_visibility_order(layout, true, {30.0f, -20.0f, 100.0f}, {});
  expect_visibility_order(layout, true, {20.0f, 30.0f, 10.0f}, {});  // eye inside the volume
}

TEST(BrickLayout, ValueRangesCoverTheApron) {
  core::Volume v({32, 16, 16}, core::DataType::kU16);
  v.as<std::uint16_t>()[v.index(17, 3, 3)] = 65535;  // inside brick x=1's core, in brick x=0's apron
  v.compute_range();
  const BrickLayout layout = make_brick_layout(v.dims(), 16);
  const auto ranges = brick_value_ranges(v, layout);
  ASSERT_EQ(ranges.size(), 4u);
  EXPECT_FLOAT_EQ(ranges[1], 1.0f);  // brick 0 max
  EXPECT_FLOAT_EQ(ranges[3], 1.0f);  // brick 1 max
  EXPECT_FLOAT_EQ(ranges[0], 0.0f);
}

}  // namespace
}  // namespace fluocast::render
