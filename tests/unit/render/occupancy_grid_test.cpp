// The skipping grid's cell merging (render/occupancy_grid.hpp): a merged cell is empty exactly when
// every cell it holds is, so the shader's cell of a sample, floor((v - 0.5) / B), finds the same
// answer on the merged grid as on the fine one wherever the merged one says "empty"; GPUs keep the
// fine grid; the software rule merges until a cell spans the samples it needs and stops at the cap.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "render/occupancy_grid.hpp"

namespace fluocast::render {
namespace {

SkipRule software() { return skip_rule_for("llvmpipe (LLVM 15.0.6, 256 bits)", false); }

TEST(OccupancyGrid, MergedCellsAreEmptyExactlyWhenAllTheirCellsAre) {
  std::mt19937 rng(7);
  for (glm::ivec3 dims : {glm::ivec3(7, 5, 3), glm::ivec3(16, 16, 4), glm::ivec3(1, 9, 2)}) {
    OccupancyGrid grid;
    reset_occupancy(grid, dims, 2);
    for (auto& c : grid.cells) c = rng() % 5 == 0 ? 1 : 0;
    const OccupancyGrid fine = grid;
    std::vector<std::uint8_t> scratch;
    // 0.4 µm voxels, step 3 voxels (1.2 µm): merged to cells of 16 voxels or the cap.
    fit_cells_to_step(grid, software(), 0.4f, 1.2f, scratch);
    EXPECT_GT(grid.cell_size, fine.cell_size);
    EXPECT_LE(grid.cell_size, kMaxSkipCell);
    const int factor = grid.cell_size / fine.cell_size;
    // Every sample position (voxel coordinate v) maps to a merged cell that is occupied whenever
    // its fine cell is: skipping over the merged grid never drops a visible sample.
    for (int z = 0; z < dims.z * 2; ++z)
      for (int y = 0; y < dims.y * 2; ++y)
        for (int x = 0; x < dims.x * 2; ++x) {
          const glm::vec3 v = glm::vec3(x, y, z) + 0.75f;
          const auto cell = [&](const OccupancyGrid& g) {
            glm::ivec3 b;
            for (int a = 0; a < 3; ++a) {
              b[a] = std::clamp(static_cast<int>(std::floor((v[a] - 0.5f) / g.cell_size)), 0, g.dims[a] - 1);
            }
            return g.cells[(static_cast<std::size_t>(b.z) * g.dims.y + b.y) * g.dims.x + b.x];
          };
          if (cell(fine) != 0) {
            EXPECT_NE(cell(grid), 0) << "sample at " << x << "," << y << "," << z;
          }
        }
    // And a merged cell is occupied only when one of its cells is (it skips all it can).
    for (int z = 0; z < grid.dims.z; ++z)
      for (int y = 0; y < grid.dims.y; ++y)
        for (int x = 0; x < grid.dims.x; ++x) {
          bool any = false;
          for (int fz = z * factor; fz < std::min(dims.z, (z + 1) * factor); ++fz)
            for (int fy = y * factor; fy < std::min(dims.y, (y + 1) * factor); ++fy)
              for (int fx = x * factor; fx < std::min(dims.x, (x + 1) * factor); ++fx)
                any = any || fine.cells[(static_cast<std::size_t>(fz) * dims.y + fy) * dims.x + fx] != 0;
          EXPECT_EQ(grid.cells[(static_cast<std::size_t>(z) * grid.dims.y + y) * grid.dims.x + x] != 0, any);
        }
  }
}

TEST(OccupancyGrid, GpusAndCountingTestsKeepTheFineGridAndSkipAnyEmptyCell) {
  const SkipRule gpu = skip_rule_for("NVIDIA H100/PCIe/SSE2", false);
  const SkipRule counting = skip_rule_for("llvmpipe (LLVM 15.0.6, 256 bits)", true);
  for (const SkipRule& rule : {gpu, counting}) {
    EXPECT_FALSE(rule.software);
    OccupancyGrid grid;
    reset_occupancy(grid, {8, 8, 8}, 2);
    std::vector<std::uint8_t> scratch;
    fit_cells_to_step(grid, rule, 0.4f, 2.4f, scratch);
    EXPECT_EQ(grid.cell_size, 2);
    EXPECT_TRUE(worth_skipping(rule, 1, 512));
    EXPECT_FALSE(worth_skipping(rule, 0, 512));
  }
  const SkipRule sw = software();
  EXPECT_TRUE(sw.software);
  EXPECT_FALSE(worth_skipping(sw, 1, 512)) << "one empty cell in 512 does not pay for the check";
  EXPECT_TRUE(worth_skipping(sw, 512, 512));
}

TEST(OccupancyGrid, FineStepsKeepCellsThatAlreadySpanTheSamples) {
  OccupancyGrid grid;
  reset_occupancy(grid, {32, 32, 8}, 8);
  std::vector<std::uint8_t> scratch;
  fit_cells_to_step(grid, software(), 1.0f, 1.0f, scratch);  // 8 samples per cell already
  EXPECT_EQ(grid.cell_size, 8);
  EXPECT_EQ(grid.dims, glm::ivec3(32, 32, 8));
  fit_cells_to_step(grid, software(), 1.0f, 100.0f, scratch);  // a huge step: up to the cap only
  EXPECT_EQ(grid.cell_size, kMaxSkipCell);
}

// What a grid is built from decides whether a later pass may keep it: the cells' identity, the
// part of each transfer function that transparent_range reads, and the step.
TEST(OccupancyInputs, ReuseOnlyWhatTheGridDependsOn) {
  GpuChannelTf tf;
  tf.color_scale = {1.0f, 0.5f, 0.2f, 1.0f};
  tf.window = {0.2f, 1.0f, 0.05f, 0.0f};
  tf.tone = {0.1f, 0.9f, 1.0f, 1.0f};
  const auto inputs = [](std::uint64_t source, const GpuChannelTf& t, float step) {
    OccupancyInputs in;
    in.add(source, t);
    in.finest_um = 0.4f;
    in.step_um = step;
    return in;
  };
  const OccupancyInputs built = inputs(7, tf, 0.8f);
  EXPECT_TRUE(inputs(7, tf, 0.8f).reusable_as(built));
  GpuChannelTf colour = tf;  // colour, luminance, gamma, shading: the grid does not read them
  colour.color_scale = {0.0f, 1.0f, 0.0f, 1.0f};
  colour.emission = {2.0f, 0.5f, 0.3f, 10.0f};
  colour.tone[2] = 2.0f;
  EXPECT_TRUE(inputs(7, colour, 0.8f).reusable_as(built));
  GpuChannelTf threshold = tf;
  threshold.window[0] = 0.3f;
  EXPECT_FALSE(inputs(7, threshold, 0.8f).reusable_as(built));
  GpuChannelTf offset = tf;
  offset.tone[0] = 0.2f;
  EXPECT_FALSE(inputs(7, offset, 0.8f).reusable_as(built));
  GpuChannelTf scale = tf;
  scale.color_scale[3] = 2.0f;
  EXPECT_FALSE(inputs(7, scale, 0.8f).reusable_as(built));
  EXPECT_FALSE(inputs(8, tf, 0.8f).reusable_as(built)) << "other cells (another upload)";
  EXPECT_FALSE(inputs(7, tf, 1.2f).reusable_as(built)) << "the step decides the merged cells";
  EXPECT_FALSE(inputs(0, tf, 0.8f).reusable_as(inputs(0, tf, 0.8f))) << "cells of unknown origin are never kept";
  OccupancyInputs two = built;
  two.add(9, tf);
  EXPECT_FALSE(two.reusable_as(built));
  EXPECT_FALSE(OccupancyInputs{}.reusable_as(OccupancyInputs{})) << "no channel, no grid";
}

}  // namespace
}  // namespace fluocast::render
