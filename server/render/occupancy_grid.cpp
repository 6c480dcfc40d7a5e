#include "render/occupancy_grid.hpp"

#include <algorithm>
#include <string>

namespace fluocast::render {

namespace {
// A software rasterizer merges cells until one spans this many samples along the finest axis, and
// skips from this share of empty merged cells on. Measured on llvmpipe (VTK comparison volumes,
// 2-16 voxel cells at steps 1-6): with 2-3 samples per cell, 30-58 % empty still made passes
// 1.2-1.4x slower than no skipping; the lead's blob volume (8-voxel cells, step 1) gained 2x.
constexpr float kSoftwareSamplesPerCell = 4.0f;
constexpr double kSoftwareMinEmptyShare = 0.5;
}  // namespace

double OccupancyGrid::empty_share() const {
  if (cells.empty()) return 0.0;
  const auto occupied = static_cast<std::size_t>(std::count(cells.begin(), cells.end(), std::uint8_t{1}));
  return 1.0 - static_cast<double>(occupied) / static_cast<double>(cells.size());
}

SkipRule skip_rule_for(const char* renderer, bool always) {
  SkipRule rule;
  if (always || renderer == nullptr) return rule;
  const std::string name = renderer;
  rule.software = name.find("llvmpipe") != std::string::npos || name.find("softpipe") != std::string::npos ||
                  name.find("SwiftShader") != std::string::npos;
  if (rule.software) rule.min_empty_share = kSoftwareMinEmptyShare;
  return rule;
}

void reset_occupancy(OccupancyGrid& grid, glm::ivec3 dims, int cell_size) {
  grid.dims = dims;
  grid.cell_size = cell_size;
  grid.cells.assign(static_cast<std::size_t>(dims.x) * dims.y * dims.z, 0);  // capacity is kept
}

void mark_visible(OccupancyGrid& grid, const GpuChannelTf& tf, const std::vector<float>& min_max) {
  const std::size_t n = std::min(grid.cells.size(), min_max.size() / 2);
  for (std::size_t b = 0; b < n; ++b) {
    if (grid.cells[b] == 0 && !transparent_range(tf, min_max[b * 2], min_max[b * 2 + 1])) grid.cells[b] = 1;
  }
}

void fit_cells_to_step(OccupancyGrid& grid, const SkipRule& rule, float finest_um, float step_um,
                       std::vector<std::uint8_t>& scratch) {
  if (!rule.software || !(step_um > 0.0f)) return;
  while (static_cast<float>(grid.cell_size) * finest_um < kSoftwareSamplesPerCell * step_um && grid.cell_size * 2 <= kMaxSkipCell &&
         (grid.dims.x > 1 || grid.dims.y > 1 || grid.dims.z > 1)) {
    // Cell b of the merged grid holds cells 2b and 2b + 1 per axis (the shader's cell of a sample,
    // floor((v - 0.5) / B), nests the same way), so its samples are exactly theirs.
    const glm::ivec3 fine = grid.dims;
    const glm::ivec3 coarse = (fine + 1) / 2;
    scratch.assign(static_cast<std::size_t>(coarse.x) * coarse.y * coarse.z, 0);
    for (int z = 0; z < fine.z; ++z)
      for (int y = 0; y < fine.y; ++y) {
        const std::uint8_t* row = &grid.cells[(static_cast<std::size_t>(z) * fine.y + y) * fine.x];
        std::uint8_t* out = &scratch[(static_cast<std::size_t>(z / 2) * coarse.y + y / 2) * coarse.x];
        for (int x = 0; x < fine.x; ++x) out[x / 2] |= row[x];
      }
    grid.cells.swap(scratch);
    grid.dims = coarse;
    grid.cell_size *= 2;
  }
}

void OccupancyInputs::add(std::uint64_t source, const GpuChannelTf& tf) {
  if (count >= kMaxChannels) return;
  const auto k = static_cast<std::size_t>(count++);
  sources[k] = source;
  // Exactly the fields transparent_range reads.
  visibility[k] = {tf.color_scale[3], tf.window[0], tf.window[1], tf.window[2], tf.window[3], tf.boundary[3], tf.tone[0]};
}

bool OccupancyInputs::reusable_as(const OccupancyInputs& built) const {
  for (int k = 0; k < count; ++k) {
    if (sources[static_cast<std::size_t>(k)] == 0) return false;
  }
  return count > 0 && *this == built;
}

bool worth_skipping(const SkipRule& rule, std::size_t empty, std::size_t cells) {
  if (empty == 0 || cells == 0) return false;
  return static_cast<double>(empty) >= rule.min_empty_share * static_cast<double>(cells);
}

}  // namespace fluocast::render
