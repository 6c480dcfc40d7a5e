// Occupancy cells of streamed channels (issue #9 p1, render/streamed_brick_ranges.hpp): derived
// from the open-time range grid, every cell holds at least the range of the voxels filtering reads
// there (the CPU twin, reference_cells, from the full voxels): the voxel one past the cell
// included, non-finite floats mapped as the upload maps them, cells clamped at the volume's far
// faces. A cell empty under a transfer function is therefore empty in the voxels. The bricks read
// while streaming make the cells over them exact.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <span>
#include <limits>
#include <memory>
#include <random>
#include <string>

#include "core/value_range_grid.hpp"
#include "render/brick_layout.hpp"
#include "render/brick_loader.hpp"
#include "render/brick_occupancy.hpp"
#include "reference/render/reference_cells.hpp"
#include "render/streamed_brick_ranges.hpp"
#include "render/volume_texture_cache.hpp"

namespace fluocast::render {
namespace {

// Reads go to `voxels` (the streamed twin's loader test); without them the source must not be
// read: cells come from the grid alone.
class UnreadSource final : public core::VoxelSource {
 public:
  explicit UnreadSource(std::shared_ptr<const core::Volume> voxels = nullptr) : voxels_(std::move(voxels)) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    if (voxels_) return voxels_->read_box(origin, size, out);
    ADD_FAILURE() << "the cells read voxels";
    return core::make_error(core::ErrorCode::kInternal, "unexpected read");
  }

 private:
  std::shared_ptr<const core::Volume> voxels_;
};

// A streamed copy of `dense` whose source carries the range grid of its voxels (as a reader's open
// pass makes it); `voxels`: what its reads return (none: it must not be read).
std::shared_ptr<core::Volume> surveyed_copy(const core::Volume& dense, std::shared_ptr<const core::Volume> voxels = nullptr) {
  auto grid = std::make_shared<core::ValueRangeGrid>(dense.dims(), dense.type());
  grid->merge_box({0, 0, 0}, dense.dims(), dense.bytes());
  auto source = std::make_shared<core::SurveyedSource>(std::make_shared<UnreadSource>(std::move(voxels)),
                                                       glm::ivec3(dense.dims().x, dense.dims().y, 1), std::move(grid));
  auto v = std::make_shared<core::Volume>(core::Volume::streamed(dense.dims(), dense.type(), dense.spacing_um(), source));
  v->set_range(dense.min_value(), dense.max_value());
  return v;
}

// Mostly zero, a few bright voxels (and, for floats, NaN, +Inf and -Inf ones).
std::shared_ptr<core::Volume> sparse_volume(glm::ivec3 dims, core::DataType type, unsigned seed) {
  auto v = std::make_shared<core::Volume>(dims, type);
  std::mt19937 rng(seed);
  for (std::size_t i = 0; i < v->voxel_count(); ++i) {
    if (rng() % 61 != 0) continue;
    const unsigned value = 1 + rng() % 200;
    switch (type) {
      case core::DataType::kU8: v->as<std::uint8_t>()[i] = static_cast<std::uint8_t>(value); break;
      case core::DataType::kU16: v->as<std::uint16_t>()[i] = static_cast<std::uint16_t>(value * 20); break;
      case core::DataType::kF32: {
        float f = static_cast<float>(value) / 3.0f;
        if (value % 17 == 0) f = std::numeric_limits<float>::quiet_NaN();
        if (value % 19 == 0) f = std::numeric_limits<float>::infinity();
        if (value % 23 == 0) f = -std::numeric_limits<float>::infinity();
        v->as<float>()[i] = f;
        break;
      }
    }
  }
  v->compute_range();
  return v;
}

std::size_t cell_at(glm::ivec3 dims, int x, int y, int z) { return (static_cast<std::size_t>(z) * dims.y + y) * dims.x + x; }

TEST(StreamedCells, HoldEveryVoxelFilteringReadsAndStayUsefullyTight) {
  for (core::DataType type : {core::DataType::kU8, core::DataType::kU16, core::DataType::kF32}) {
    for (glm::ivec3 dims : {glm::ivec3(37, 29, 13), glm::ivec3(64, 48, 20)}) {
      for (int cell_size : {2, 4, 8}) {
        SCOPED_TRACE(std::string(core::data_type_name(type)) + " " + std::to_string(dims.x) + "x" + std::to_string(dims.y) + "x" +
                     std::to_string(dims.z) + " cells of " + std::to_string(cell_size));
        auto dense = sparse_volume(dims, type, 11u + static_cast<unsigned>(cell_size));
        auto streamed = surveyed_copy(*dense);
        glm::ivec3 cell_dims;
        const std::vector<float> cells = streamed_cell_min_max(*streamed, cell_size, cell_dims);
        const reference::ReferenceCells exact = reference::reference_cells(*dense, cell_size);
        ASSERT_EQ(cell_dims, exact.dims);
        ASSERT_EQ(cells.size(), exact.lo.size() * 2);
        std::size_t exact_empty = 0, derived_empty = 0;
        for (std::size_t i = 0; i < exact.lo.size(); ++i) {
          const double slack = 1e-6 * std::max(1.0, std::abs(exact.hi[i]));
          EXPECT_LE(cells[i * 2], exact.lo[i] + slack) << "cell " << i;
          EXPECT_GE(cells[i * 2 + 1], exact.hi[i] - slack) << "cell " << i;
          exact_empty += exact.hi[i] <= 0.0 ? 1 : 0;
          derived_empty += cells[i * 2 + 1] <= 0.0f ? 1 : 0;
        }
        // Grid cells reach past a cell, so fewer cells are empty than in the voxels, but not none.
        EXPECT_LE(derived_empty, exact_empty);
        if (cell_size == 2) {
          EXPECT_GT(derived_empty, 0u);
        }
      }
    }
  }
}

TEST(StreamedCells, TheTwinIsTheInMemoryCells) {
  for (core::DataType type : {core::DataType::kU8, core::DataType::kF32}) {
    auto dense = sparse_volume({23, 17, 9}, type, 5);
    glm::ivec3 dims;
    const std::vector<float> in_memory = brick_min_max(*dense, 4, dims);
    const reference::ReferenceCells exact = reference::reference_cells(*dense, 4);
    ASSERT_EQ(dims, exact.dims);
    for (std::size_t i = 0; i < exact.lo.size(); ++i) {
      EXPECT_NEAR(in_memory[i * 2], exact.lo[i], 1e-6 * std::max(1.0, std::abs(exact.lo[i])));
      EXPECT_NEAR(in_memory[i * 2 + 1], exact.hi[i], 1e-6 * std::max(1.0, std::abs(exact.hi[i])));
    }
  }
}

// The voxel just past a cell (x = B) is read by filtering inside it: the cell is not empty.
TEST(StreamedCells, TheVoxelOnePastACellCountsInIt) {
  core::Volume dense({16, 16, 16}, core::DataType::kU16);
  dense.as<std::uint16_t>()[dense.index(4, 0, 0)] = 6000;
  dense.compute_range();
  auto streamed = surveyed_copy(dense);
  ASSERT_EQ(core::surveyed_source(*streamed)->ranges()->cell_edge(), 2);
  glm::ivec3 cell_dims;
  const std::vector<float> cells = streamed_cell_min_max(*streamed, 4, cell_dims);
  ASSERT_EQ(cell_dims, glm::ivec3(4));
  EXPECT_FLOAT_EQ(cells[cell_at(cell_dims, 0, 0, 0) * 2 + 1], 6000.0f / 65535.0f) << "voxel 4 is read from cell 0";
  EXPECT_FLOAT_EQ(cells[cell_at(cell_dims, 1, 0, 0) * 2 + 1], 6000.0f / 65535.0f);
  EXPECT_EQ(cells[cell_at(cell_dims, 2, 0, 0) * 2 + 1], 0.0f) << "two cells on: empty";
  EXPECT_EQ(cells[cell_at(cell_dims, 0, 1, 0) * 2 + 1], 0.0f);
  // The last cell of an odd-sized axis reads up to the volume's last voxel, not past it.
  core::Volume odd({10, 4, 4}, core::DataType::kU8);
  odd.as<std::uint8_t>()[odd.index(9, 3, 3)] = 200;
  odd.compute_range();
  const std::vector<float> edge = streamed_cell_min_max(*surveyed_copy(odd), 4, cell_dims);
  ASSERT_EQ(cell_dims, glm::ivec3(3, 1, 1));
  EXPECT_FLOAT_EQ(edge[2 * 2 + 1], 200.0f / 255.0f);
  EXPECT_EQ(edge[0 * 2 + 1], 0.0f);
}

// NaN and -Inf reach the GPU as 0, +Inf as the channel's max: a cell holding only +Inf is
// bright, one holding NaN next to values spans 0 too (an inverted transfer function shows 0).
TEST(StreamedCells, NonFiniteFloatsCountAsTheUploadMapsThem) {
  core::Volume dense({16, 8, 8}, core::DataType::kF32);
  auto f = dense.as<float>();
  std::fill(f.begin(), f.end(), 5.0f);
  f[dense.index(0, 0, 0)] = std::numeric_limits<float>::quiet_NaN();
  f[dense.index(9, 0, 0)] = std::numeric_limits<float>::infinity();
  f[dense.index(13, 7, 7)] = -std::numeric_limits<float>::infinity();
  f[dense.index(6, 6, 6)] = 40.0f;
  dense.compute_range();
  ASSERT_EQ(dense.max_value(), 40.0);
  glm::ivec3 cell_dims;
  const std::vector<float> cells = streamed_cell_min_max(*surveyed_copy(dense), 4, cell_dims);
  ASSERT_EQ(cell_dims, glm::ivec3(4, 2, 2));
  EXPECT_EQ(cells[cell_at(cell_dims, 0, 0, 0) * 2], 0.0f) << "NaN as 0";
  EXPECT_EQ(cells[cell_at(cell_dims, 2, 0, 0) * 2 + 1], 40.0f) << "+Inf as the channel's max";
  EXPECT_EQ(cells[cell_at(cell_dims, 3, 1, 1) * 2], 0.0f) << "-Inf as 0";
  EXPECT_EQ(cells[cell_at(cell_dims, 1, 1, 1) * 2 + 1], 40.0f);
  EXPECT_EQ(cells[cell_at(cell_dims, 3, 0, 0) * 2], 5.0f) << "no non-finite voxel reaches this cell";
  EXPECT_EQ(cells[cell_at(cell_dims, 3, 0, 0) * 2 + 1], 5.0f);
}

// The bricks read while streaming make their cells exact: once every brick of a layout has been
// read, the cells equal the twin's from the full voxels, whatever the order (each cell's reach
// lies in the texture box of the brick whose core holds it).
TEST(StreamedCells, EveryBrickReadMakesTheCellsExact) {
  for (core::DataType type : {core::DataType::kU8, core::DataType::kU16, core::DataType::kF32}) {
    for (int cell_size : {2, 4, 8}) {
      SCOPED_TRACE(std::string(core::data_type_name(type)) + " cells of " + std::to_string(cell_size));
      const glm::ivec3 dims(70, 45, 23);  // bricks clipped at the far faces
      auto dense = sparse_volume(dims, type, 3u + static_cast<unsigned>(cell_size));
      auto streamed = surveyed_copy(*dense);
      glm::ivec3 cell_dims;
      std::vector<float> cells = streamed_cell_min_max(*streamed, cell_size, cell_dims);
      const reference::ReferenceCells exact = reference::reference_cells(*dense, cell_size);
      const BrickLayout layout = make_brick_layout(dims, 16);
      std::vector<int> order(layout.bricks.size());
      for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(order.size() - 1 - i);
      const float top = static_cast<float>(std::max(dense->max_value(), 0.0));
      for (int index : order) {
        const Brick& brick = layout.bricks[static_cast<std::size_t>(index)];
        std::vector<std::byte> box(brick.tex_voxels() * core::bytes_per_voxel(type));
        ASSERT_TRUE(dense->read_box(brick.tex_lo, brick.tex_size(), box).ok());
        if (type == core::DataType::kF32) {  // as the brick cache holds it
          float* values = reinterpret_cast<float*>(box.data());
          for (std::size_t i = 0; i < brick.tex_voxels(); ++i) values[i] = finite_voxel(values[i], top);
        }
        exact_cells_from_brick(cells, cell_dims, cell_size, *streamed, brick, box);
        // A box of the wrong size changes nothing.
        exact_cells_from_brick(cells, cell_dims, cell_size, *streamed, brick, std::span<const std::byte>(box).first(1));
      }
      std::size_t tighter = 0;
      const std::vector<float> derived = streamed_cell_min_max(*streamed, cell_size, cell_dims);
      for (std::size_t i = 0; i < exact.lo.size(); ++i) {
        EXPECT_NEAR(cells[i * 2], exact.lo[i], 1e-6 * std::max(1.0, std::abs(exact.lo[i]))) << "cell " << i;
        EXPECT_NEAR(cells[i * 2 + 1], exact.hi[i], 1e-6 * std::max(1.0, std::abs(exact.hi[i]))) << "cell " << i;
        tighter += cells[i * 2 + 1] < derived[i * 2 + 1] ? 1 : 0;
      }
      EXPECT_GT(tighter, 0u) << "the grid's cells reach past; the exact ones do not";
    }
  }
}

// The exact cells of streamed bricks are computed where the bricks are read (the loader's
// threads) and copied into the channel's cells on upload: the same cells as before, the twin's.
TEST(StreamedCells, TheLoaderComputesEveryBricksExactCells) {
  for (core::DataType type : {core::DataType::kU16, core::DataType::kF32}) {
    SCOPED_TRACE(core::data_type_name(type));
    const glm::ivec3 dims(70, 45, 23);
    const std::shared_ptr<const core::Volume> dense = sparse_volume(dims, type, 17u);
    auto streamed = surveyed_copy(*dense, dense);
    const int cell_size = streamed_cell_size(dims);
    glm::ivec3 cell_dims;
    std::vector<float> cells = streamed_cell_min_max(*streamed, cell_size, cell_dims);
    const reference::ReferenceCells exact = reference::reference_cells(*dense, cell_size);
    const BrickLayout layout = make_brick_layout(dims, 16);
    BrickLoader loader(2, layout.bricks.size());
    for (std::size_t i = 0; i < layout.bricks.size(); ++i) {
      const Brick& brick = layout.bricks[i];
      BrickLoadRequest request;
      request.ticket = i;
      request.volume = streamed;
      request.origin = brick.tex_lo;
      request.size = brick.tex_size();
      request.bytes = brick.tex_voxels() * core::bytes_per_voxel(type);
      request.cell_size = cell_size;
      request.cell_bytes = exact_brick_cells_bytes(dims, cell_size, brick.tex_lo, brick.tex_size());
      ASSERT_TRUE(loader.submit(request));
    }
    std::vector<BrickLoadResult> results;
    while (results.size() < layout.bricks.size()) loader.wait(results);
    for (const BrickLoadResult& r : results) {
      ASSERT_TRUE(r.status.ok());
      ASSERT_TRUE(r.cells);
      const Brick& brick = layout.bricks[r.ticket];
      EXPECT_EQ(r.cells->byte_size(), exact_brick_cells_bytes(dims, cell_size, brick.tex_lo, brick.tex_size()))
          << "what the host budget reserved for them";
      apply_brick_cells(cells, cell_dims, cell_size, *r.cells);
    }
    for (std::size_t i = 0; i < exact.lo.size(); ++i) {
      EXPECT_NEAR(cells[i * 2], exact.lo[i], 1e-6 * std::max(1.0, std::abs(exact.lo[i]))) << "cell " << i;
      EXPECT_NEAR(cells[i * 2 + 1], exact.hi[i], 1e-6 * std::max(1.0, std::abs(exact.hi[i]))) << "cell " << i;
    }
    BrickLoadRequest plain;  // no cell size: no cells
    plain.ticket = 99;
    plain.volume = streamed;
    plain.size = {4, 4, 4};
    plain.bytes = 64 * core::bytes_per_voxel(type);
    ASSERT_TRUE(loader.submit(plain));
    results.clear();
    loader.wait(results);
    ASSERT_EQ(results.size(), 1u);
    EXPECT_FALSE(results[0].cells);
  }
}

// Streamed timepoints hold no voxels, so many may be alive at once: the cell sets held stay within
// kMaxCellBytes (least recently used out), while a pass of kMaxChannels such channels keeps all of its own.
TEST(StreamedCells, CellSetsHeldStayBounded) {
  const glm::ivec3 dims(2048, 2048, 256);
  std::vector<std::shared_ptr<const core::Volume>> volumes;
  for (int i = 0; i < kMaxChannels + 3; ++i) {
    auto grid = std::make_shared<core::ValueRangeGrid>(dims, core::DataType::kU16);
    auto source = std::make_shared<core::SurveyedSource>(std::make_shared<UnreadSource>(), glm::ivec3(dims.x, dims.y, 1), grid);
    auto v = std::make_shared<core::Volume>(core::Volume::streamed(dims, core::DataType::kU16, {1.0, 1.0, 1.0}, source));
    v->set_range(0.0, 4095.0);
    volumes.push_back(std::move(v));
  }
  FrameSetup f;
  f.step_um = 1.0f;
  GpuChannelTf tf{};
  tf.color_scale[3] = 1.0f;
  tf.window[0] = 0.05f;
  tf.window[1] = 1.0f;
  for (int i = 0; i < kMaxChannels; ++i) f.channel_block.push_back(tf);
  BrickOccupancy occupancy(SkipRule{}, false);
  const std::size_t per_channel = std::size_t{16} << 20;
  const auto pass = [&](int first_volume, int count) {
    std::array<std::shared_ptr<const core::Volume>, kMaxChannels> block{};
    for (int i = 0; i < count; ++i) block[static_cast<std::size_t>(i)] = volumes[static_cast<std::size_t>(first_volume + i)];
    return occupancy.begin_pass(f, block, 0, count);
  };
  ASSERT_TRUE(pass(0, kMaxChannels));
  EXPECT_EQ(occupancy.cell_bytes(), kMaxChannels * per_channel) << "the pass holds the cells of all its channels";
  for (int i = kMaxChannels; i < kMaxChannels + 3; ++i) {
    ASSERT_TRUE(pass(i, 1));
    EXPECT_LE(occupancy.cell_bytes(), BrickOccupancy::kMaxCellBytes);
  }
  ASSERT_TRUE(pass(1, kMaxChannels)) << "cells dropped are derived again";
  EXPECT_LE(occupancy.cell_bytes(), BrickOccupancy::kMaxCellBytes);
  EXPECT_EQ(occupancy.counts().builds, 5u);
}

TEST(StreamedCells, NoGridNoCells) {
  core::Volume dense({8, 8, 8}, core::DataType::kU8);
  auto source = std::make_shared<UnreadSource>();
  auto plain = core::Volume::streamed(dense.dims(), dense.type(), dense.spacing_um(), source);
  glm::ivec3 cell_dims(1);
  EXPECT_TRUE(streamed_cell_min_max(plain, 2, cell_dims).empty());
  EXPECT_EQ(cell_dims, glm::ivec3(0));
}

// Streamed channels share the in-memory cell size (one grid per pass) up to 2048x2048x256, where
// the cells take 16 MiB; larger channels get coarser cells, so they never take more.
TEST(StreamedCells, CellSizeMatchesInMemoryChannelsAndBoundsTheBytes) {
  for (glm::ivec3 dims : {glm::ivec3(128, 128, 80), glm::ivec3(512, 512, 512), glm::ivec3(2048, 2048, 256)}) {
    EXPECT_EQ(streamed_cell_size(dims), occupancy_brick_size(dims));
  }
  const glm::ivec3 big(2048, 2048, 256);
  const glm::ivec3 cells = big / streamed_cell_size(big);
  EXPECT_EQ(static_cast<std::size_t>(cells.x) * cells.y * cells.z * 2 * sizeof(float), std::size_t{16} << 20);
  for (glm::ivec3 dims : {glm::ivec3(4096, 4096, 512), glm::ivec3(8192, 8192, 1024)}) {
    const int size = streamed_cell_size(dims);
    const glm::i64vec3 n = (glm::i64vec3(dims) + std::int64_t{size - 1}) / std::int64_t{size};
    EXPECT_GT(size, occupancy_brick_size(dims));
    EXPECT_LE(static_cast<std::size_t>(n.x * n.y * n.z), kMaxStreamedCells);
  }
}

}  // namespace
}  // namespace fluocast::render
