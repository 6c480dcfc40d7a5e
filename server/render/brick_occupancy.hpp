#pragma once
// Empty-space skipping inside bricks (issue #4 p7, #9 p1): the whole path's occupancy cells
// (volume_texture_cache.hpp: per cell of occupancy_brick_size(dims) voxels the min/max of every
// voxel filtering reads from it) computed once per in-memory channel volume, turned per pass into
// one grid over the whole volume under the pass's transfer functions, and read by the brick
// passes that have empty cells, with raycast.frag.glsl's test in the volume's voxel coordinates
// (same sample positions: the image does not change). Streamed volumes (their voxels are never
// all on the host) get conservative cells from their reader's open-time range grid
// (streamed_brick_ranges.hpp), made exact brick by brick as bricks are uploaded (refine);
// without a grid their passes skip only whole bricks. In-memory channels of many voxels get
// their cells from a CellWorker: until they arrive (begin_frame) their passes skip only whole
// bricks. GL thread only.
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <unordered_map>
#include <vector>

#include "core/volume.hpp"
#include "gpu/gl_objects.hpp"
#include "gpu/shader_library.hpp"
#include "render/brick_layout.hpp"
#include "render/cell_worker.hpp"
#include "render/frame_setup.hpp"
#include "render/occupancy_grid.hpp"
#include "render/occupancy_texture.hpp"
#include "render/streamed_brick_ranges.hpp"

namespace fluocast::render {

class BrickOccupancy {
 public:
  // `rule`: the whole path's (occupancy_grid.hpp; a brick skips when enough of its part of the
  // pass's grid is empty). `count_skipped_samples` (tests): the passes count skipped samples
  // with a shader atomic.
  // In-memory channels of `worker_min_voxels` voxels or more get their cells from a worker
  // (`hooks`: tests'); smaller ones on their first pass.
  BrickOccupancy(SkipRule rule, bool count_skipped_samples, std::size_t worker_min_voxels = std::size_t{1} << 21,
                 CellWorkerHooks hooks = {});
  BrickOccupancy(const BrickOccupancy&) = delete;
  BrickOccupancy& operator=(const BrickOccupancy&) = delete;

  // Starts a pass over block channels [first, first + count) of `volumes` (the frame's block
  // channel volumes): fills its grid from their cells under f's transfer functions (or keeps the one
  // built from the same cells, transfer functions and step: OccupancyCache). False when
  // some channel has no cells (streamed without a range grid) or the cells are not of one grid:
  // no brick skips then.
  bool begin_pass(const FrameSetup& f, const std::array<std::shared_ptr<const core::Volume>, kMaxChannels>& volumes,
                  int first, int count);
  // A streamed channel's brick `index` of `layout` was uploaded with its exact cells (computed
  // where it was read: BrickCache::acquire's uploaded_cells): they replace the grid-derived ones
  // (which reach past them), a copy. They take effect at the next begin_frame.
  void refine(const std::shared_ptr<const core::Volume>& volume, const BrickLayout& layout, int index,
              const BrickCells& exact);
  // Once per frame, before its passes: cells computed by the worker are taken in (with a new
  // revision); cells refined since they were last renewed get a new
  // revision (their passes rebuild their grids), at most once a frame and, after the first time,
  // no sooner than kRefreshNsPerCell per cell since the last: a grid of 2M cells (2048x2048x256)
  // takes 17-29 ms to rebuild on llvmpipe's host, so while bricks stream in the rebuilds take at
  // most about a tenth of the render thread.
  void begin_frame();
  static constexpr double kRefreshNsPerCell = 100.0;
  // Whether the pass of `brick` (in the pass begun last) steps over empty cells: enough of the
  // grid's cells over its core are empty (SkipRule).
  bool skips(const Brick& brick) const;
  // The pass's grid on `unit` and the skip uniforms of `program` (a grid is uploaded once after it is built).
  void bind(const gpu::ShaderProgram& program, GLuint unit);
  bool counts_skipped_samples() const { return static_cast<bool>(counter_); }
  // The skipping variant of the pass being drawn (null: none; brick passes use the plain one).
  void set_pass_program(const gpu::ShaderProgram* program) { pass_program_ = program; }
  const gpu::ShaderProgram* pass_program() const { return pass_program_; }
  // Samples skipped since the last call (0 unless counting); resets the counter.
  std::uint64_t take_skipped_samples();
  const OccupancyCounts& counts() const { return grids_.counts(); }  // since creation
  // Host bytes of the cell sets held (at most kMaxCellBytes, or the cells of the pass being begun).
  std::size_t cell_bytes() const;
  // A frame's kMaxChannels channels of 2048x2048x256 (16 MiB of cells each).
  static constexpr std::size_t kMaxCellBytes = std::size_t{kMaxChannels} * 16 * (std::size_t{1} << 20);
  void drop_expired();

 private:
  struct Cells {
    std::weak_ptr<const core::Volume> owner;
    std::vector<float> min_max;  // (min, max) per cell, x fastest
    glm::ivec3 dims{0};
    int size = 0;
    std::uint64_t last_use = 0;
    std::uint64_t revision = 0;  // unique per computed set of cells (what a cached grid was built from)
    // Streamed: the bricks (of layout core `refined_core`) whose cells are exact, and whether some
    // became exact since the revision was set.
    std::vector<std::uint8_t> refined;
    int refined_core = 0;
    bool refined_since = false;
    std::chrono::steady_clock::time_point renewed{};  // when refined cells last got a revision (never: epoch)
    std::uint64_t computing = 0;  // the worker's ticket while it computes these cells (0: none)
  };
  const Cells* cells_of(const std::shared_ptr<const core::Volume>& volume);
  void take_computed_cells();

  SkipRule rule_;
  std::unordered_map<const core::Volume*, Cells> cells_;
  std::uint64_t clock_ = 0;
  std::uint64_t pass_start_ = 0;  // clock_ when the last pass began: cells used since are not evicted
  std::uint64_t cells_made_ = 0;
  OccupancyCache grids_;
  OccupancyCache::Entry* pass_ = nullptr;  // this pass's grid (null: none)
  std::vector<std::uint8_t> scratch_;  // merging cells (capacity kept)
  gpu::Buffer counter_;
  const gpu::ShaderProgram* pass_program_ = nullptr;
  const std::size_t worker_min_voxels_;
  std::uint64_t tickets_ = 0;
  std::vector<CellResult> computed_;  // collected from the worker (capacity kept)
  CellWorker worker_;  // last: stopped and joined before the cells it would fill go
};

}  // namespace fluocast::render
