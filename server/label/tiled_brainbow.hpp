#pragma once
// Synthetic Brainbow of a channel that cannot be labelled whole (issue #9 p5): streamed from disk,
// or in memory but over the GPU budget. The channel is cut into tiles (a core of whole 32³ bricks
// plus a halo of a few voxels on every side, clamped to the channel); tiles whose core the range
// grid shows below the foreground threshold are never read. Each tile box is labelled on its own
// by the in-memory engine (BrainbowCpu here, GpuLabelJob on the render thread: the caller runs it),
// its halo is cropped, and the IDs of neighbouring tiles are stitched where they agree: in the slab
// of `halo` voxels on each side of a shared face both tiles labelled the same voxels, and a pair of
// IDs that covers at least `min_agreement` of the smaller one's voxels there is merged (a
// union-find over provisional IDs, as sparse_mask_components merges across brick borders). Tiles
// that meet at an edge or a corner join through the tiles between them (whose boxes hold the edge
// or corner, so their halo IDs meet both); where all of those were skipped (no foreground in their
// cores), the two are compared the same way over the (2·halo)² column along the edge or the
// (2·halo)³ block at the corner, so a thin cell passing diagonally from one to the other stays one.
//
// Deviations from the whole-volume run (measured in tests/unit/label/tiled_brainbow_test.cpp and
// tests/bench/label): IDs travel one voxel per iteration, so a tile sees only `halo` voxels of
// context past its core; the size constraint (Alg. 5.5) counts a component's voxels inside the
// tile box, not over the whole channel. The shuffled IDs and the noise are the tile's own, so IDs
// differ from a whole run's; the partition is what is compared.
//
// IDs are numbered 1..K in tile raster order, then raster order of first voxel inside the tile box:
// the same seed, tiling and channel give the same IDs. Memory: one tile box at a time (intensity
// and IDs), the faces still to be compared, one entry per provisional ID, and the output's 32³
// label bricks (a palette + 16-bit indices each), all bounded (kResourceExhausted beyond).
// Plain data, no GL; one object is used from one thread at a time, read_tile from any thread.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <unordered_map>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "label/brainbow.hpp"
#include "label/components.hpp"
#include "label/label_volume.hpp"
#include "label/palette.hpp"
#include "render/host_label_ids.hpp"

namespace fluocast::core {
class ValueRangeGrid;
}

namespace fluocast::label {

struct TiledBrainbowOptions {
  int tile_core = 64;  // core edge in voxels, a multiple of 32 (the output's bricks)
  // Voxels of context on each side of the core, and the stitching slab. Measured on touching
  // cells (tests/bench/label/tiled_brainbow_bench.cpp, 160×160×48): 4 to 16 agree with the whole
  // run alike; 1 and 2 lose cells cut by faces (IoU against the cells 0.66–0.77 vs 0.86).
  int halo = 4;
  // A pair of IDs (one per tile) is merged when its shared voxels in the face slab are at least
  // this fraction of the smaller ID's voxels there.
  double min_agreement = 0.5;
  std::size_t max_bookkeeping_bytes = std::size_t{256} << 20;  // provisional IDs, faces, adjacency
  std::size_t max_label_bytes = std::size_t{512} << 20;       // the output's label bricks
};

// The tile core edge for a GPU budget: the largest multiple of 32 (at most `largest`) whose tile
// box (core + 2·halo per axis) the engine's GPU memory (brainbow_gpu_bytes) fits in `budget_bytes`;
// 0 when not even a 32³ core fits.
int tile_core_for_budget(std::size_t budget_bytes, const BrainbowParams& params, int halo, int largest = 256);

struct BrainbowTile {
  std::size_t index = 0;  // raster index in the tile grid (x fastest)
  glm::ivec3 grid{0};     // tile position in the grid
  glm::ivec3 core_lo{0}, core_hi{0};  // the voxels this tile labels, [lo, hi)
  glm::ivec3 lo{0}, hi{0};            // core ± halo clamped to the channel: read and labelled
  glm::ivec3 size() const { return hi - lo; }
};

// A tile box read from the channel and cropped to its foreground (plus the measure's reach, so
// the crop changes no voxel's measure): storage bytes (for the component statistics) and the
// intensities normalized by the whole channel's scale (what the in-memory engines label).
// `tile.lo/hi` is the cropped box; empty when the box holds no foreground voxel.
struct TileIntensity {
  BrainbowTile tile;
  std::vector<std::byte> raw;
  std::vector<float> normalized;
  std::size_t voxels_read = 0;  // the whole tile box
  bool empty() const { return raw.empty(); }
};

struct TiledBrainbowResult {
  ComponentTable table;
  ColorTable colors;
  std::vector<Rgb8> lookup;  // indexed by ID, entry 0 black
  std::shared_ptr<const render::HostLabelIds> labels;  // 32³ bricks holding IDs only
  int tile_core = 0;
  int halo = 0;
  std::size_t tiles = 0;          // tiles labelled
  std::size_t tiles_skipped = 0;  // tiles the range grid showed below the threshold (never read)
  std::size_t voxels_read = 0;    // channel voxels read (tile boxes, halos included)
  std::size_t provisional = 0;    // IDs before the stitching
  std::size_t merges = 0;         // pairs merged across tile faces
  std::size_t peak_bookkeeping_bytes = 0;
};

// Reads a tile box of `channel` (normalized with `inverse_scale`, intensity_inverse_scale's value)
// and crops it to the voxels at or above `threshold`; what TiledBrainbow::read_tile does, for
// reader threads that must not hold the engine.
core::Result<TileIntensity> read_brainbow_tile(const core::Volume& channel, double inverse_scale, float threshold,
                                               const BrainbowTile& tile);

class TiledBrainbow {
 public:
  // `channel` stays alive (shared) while tiles are read; params are validated.
  static core::Result<std::unique_ptr<TiledBrainbow>> create(std::shared_ptr<const core::Volume> channel,
                                                            BrainbowParams params, TiledBrainbowOptions options = {});

  const BrainbowParams& params() const { return params_; }
  const TiledBrainbowOptions& options() const { return options_; }
  glm::ivec3 tile_grid() const { return grid_; }
  const std::shared_ptr<const core::Volume>& channel() const { return channel_; }
  double inverse_scale() const { return inverse_scale_; }

  // The next tile that may hold foreground (raster order), or nullopt when every tile is given.
  // Tiles skipped on the way are counted, never read. A caller may take tiles ahead (to read one
  // while another is labelled) but must add() them in the order given.
  std::optional<BrainbowTile> next_tile();
  // Reads the tile box from the channel (a streamed channel reads from disk: call it off the render
  // thread). Thread-safe: touches only the channel.
  core::Result<TileIntensity> read_tile(const BrainbowTile& tile) const;
  // The tile's Brainbow IDs (any nonzero values, the cropped box's dims; none for an empty tile):
  // crops the halo, stitches, keeps the core's bricks.
  core::Status add(const TileIntensity& tile, const LabelVolume& ids);
  // Tiles handled (labelled or skipped), of all tiles.
  std::size_t tiles_handled() const { return next_ - pending_.size(); }
  std::size_t tiles_total() const;
  double fraction() const;
  // After next_tile() returned nullopt: final IDs, statistics, colours. The object is spent.
  core::Result<TiledBrainbowResult> finish();

 private:
  struct Provisional {
    std::uint32_t parent = 0;
    ComponentSums sums;  // of its core voxels
  };
  struct Face {  // a tile's provisional IDs in the slab it shares with a later tile
    glm::ivec3 lo{0}, size{0};
    std::vector<std::uint32_t> ids;
  };
  // The 13 of a tile's 26 neighbours that come later in raster order (3 across a face, 6 across
  // an edge, 4 across a corner): each gets a slab from it.
  static constexpr int kLaterNeighbours = 13;
  static glm::ivec3 later_neighbour(int k);
  struct Brick {  // provisional IDs of one 32³ output brick
    glm::ivec3 origin{0};
    std::vector<std::uint32_t> palette;  // palette[0] = 0
    std::vector<std::uint16_t> index;
  };

  TiledBrainbow() = default;
  std::uint32_t provisional_at(const std::vector<std::uint32_t>& ids, const BrainbowTile& box, glm::ivec3 voxel) const;
  BrainbowTile tile_at(glm::ivec3 g) const;
  bool may_hold_foreground(const BrainbowTile& tile) const;
  // Whether the tile at `g` and its neighbour at g + offset meet only across their edge or corner:
  // a face, or every other tile of the block between them skipped (no foreground in its core).
  bool meets_only_across(glm::ivec3 g, glm::ivec3 offset) const;
  std::uint32_t find(std::uint32_t p);
  void unite(std::uint32_t a, std::uint32_t b);
  core::Status check_bookkeeping();
  void compare_face(const Face& earlier, const Face& ours);
  Face face_of(const std::vector<std::uint32_t>& ids, const BrainbowTile& tile, glm::ivec3 lo, glm::ivec3 hi) const;

  std::shared_ptr<const core::Volume> channel_;
  const core::ValueRangeGrid* ranges_ = nullptr;
  std::shared_ptr<const core::ValueRangeGrid> own_ranges_;  // built for an in-memory channel
  BrainbowParams params_;
  TiledBrainbowOptions options_;
  glm::ivec3 dims_{0};
  glm::ivec3 grid_{0};
  double inverse_scale_ = 0.0;
  std::size_t next_ = 0;  // next raster index to look at
  std::deque<std::size_t> pending_;  // tiles given, not yet added
  std::vector<bool> skipped_;         // per tile: below the threshold (no slab is kept for it)
  std::vector<Provisional> provisional_;  // index 0 unused (background)
  std::map<std::pair<std::size_t, int>, Face> faces_;  // (later tile index, later_neighbour k) → earlier tile's slab
  std::size_t face_bytes_ = 0;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> touching_;  // provisional IDs that touch
  std::vector<Brick> bricks_;
  std::size_t brick_bytes_ = 0;
  TiledBrainbowResult stats_;
};

using TileProgress = std::function<bool(double)>;  // fraction done; false cancels (kCancelled)

// The whole run with the CPU engine (BrainbowCpu per tile), for off-render-thread callers and as
// the twin of the render thread's GPU tiles. Bounded as the options say; cancel through progress.
core::Result<TiledBrainbowResult> tiled_brainbow_cpu(std::shared_ptr<const core::Volume> channel,
                                                     const BrainbowParams& params,
                                                     const TiledBrainbowOptions& options = {},
                                                     const TileProgress& progress = {});

}  // namespace fluocast::label
