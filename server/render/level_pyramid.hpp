#pragma once
// Multiresolution (issue #9): a 2x pyramid of a timepoint, each level a Timepoint of its own so
// every render path (whole textures or bricks) draws it unchanged. Anisotropy-aware: an axis is
// halved only while its voxel is finer than twice the finest axis (z of a confocal stack with
// 0.4 x 0.4 x 1.2 µm voxels stays until x/y catch up). Levels keep the dataset box: level spacing =
// base extent / level dims. Levels come from the file (Timepoint::levels, OME-Zarr multiscales)
// or are built on a background thread (PyramidBuilder) while the full resolution is shown.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <glm/vec3.hpp>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/scene.hpp"
#include "render/frame_setup.hpp"

namespace fluocast::render {

// Per-axis factors (1 or 2) for the level below one with these voxel sizes and dims.
glm::ivec3 pyramid_factors(glm::dvec3 voxel_um, glm::ivec3 dims);
// One level down: box average over each factor block (blocks clipped at the far border), rounded
// to nearest for integer types; dims = ceil(dims / factor); spacing keeps the box extent.
// Null for a streamed volume (no voxels in memory: build_streamed_pyramid reads it box by box).
std::shared_ptr<core::Volume> downsample(const core::Volume& volume, glm::ivec3 factor);

struct LevelPyramid {
  // levels[0] is the base timepoint itself (null in pyramids handed out by PyramidBuilder, which
  // never keeps a base alive); levels[l] has every channel at level l, or is null when the level
  // was not kept (the finest levels of a streamed timepoint that do not fit the bound).
  std::vector<std::shared_ptr<const core::Timepoint>> levels;
  bool from_file = false;
  bool complete = true;  // false while PyramidBuilder is still adding coarser levels
  // Voxel size of every level, kept or not (streamed pyramids); empty: read it off the levels.
  std::vector<glm::dvec3> voxel_um;
};

// Levels until the largest side is at most `min_side` voxels (or `max_levels` levels in all).
// `on_level`, when set, sees the pyramid so far (complete = false) after each level but the last.
std::shared_ptr<LevelPyramid> build_pyramid(std::shared_ptr<const core::Timepoint> base, int min_side = 32,
                                            int max_levels = 8,
                                            const std::function<void(const LevelPyramid&)>& on_level = {});
// The file's levels (Timepoint::levels) as a pyramid, or null when it has none.
std::shared_ptr<LevelPyramid> pyramid_from_file(const std::shared_ptr<const core::Timepoint>& base);

// The coarsest level whose finest voxel is no larger than one pixel of a `height`-pixel view of
// `camera` (so interactive frames sample about one voxel per pixel); 0 when none is coarser.
// Levels that were not kept (null entries of a streamed pyramid) are never drawn: when the
// footprint picks one, the next coarser kept level is used (an in-memory level is faster than
// the base streamed from disk, and the still tier refines anyway), else the base.
int level_for_footprint(const LevelPyramid& pyramid, const core::Camera& camera, int height);

// The frame set-up of `level` (a coarser copy of the timepoint `base` was made from) for the same
// scene: the level's sampling (steps of its finest voxel), over the base's box, with the base's
// intensity scales and opacity per µm, so only the resolution changes between tiers.
core::Result<FrameSetup> make_level_frame_setup(const FrameSetup& base, const core::Timepoint& level,
                                                const core::Scene& scene, int width, int height);

// Bounds of a pyramid built from a streamed timepoint (streamed_pyramid.hpp).
struct StreamedPyramidOptions {
  std::size_t kept_bytes = std::size_t{128} << 20;  // the kept levels (all channels); PyramidBuilder: of all streamed timepoints together
  std::size_t box_bytes = std::size_t{8} << 20;     // base voxels read at once (or one read granule times the blocks, if larger)
  int min_side = 32;                                 // as build_pyramid
  int max_levels = 8;
};

// Builds pyramids off the render thread, one at a time; the most recent request wins (a bounded
// single slot). Levels are published as they are built (finest first, `complete` false until the
// last), so the interactive tier can use level 1 while coarser ones are still being made.
// Pyramids are kept while their base timepoint lives (at most `max_pyramids`).
// Streamed timepoints (no voxels in memory, no file levels) get levels read box by box from their
// sources (streamed_pyramid.hpp): the levels kept for all streamed timepoints together stay within
// `streamed.kept_bytes` (the least recently used are dropped to make room), levels over it are
// not kept, and a build stops as soon as its timepoint is dropped. find_or_request() never blocks
// on a build. Thread-safe.
class PyramidBuilder {
 public:
  explicit PyramidBuilder(std::size_t max_pyramids = 8, StreamedPyramidOptions streamed = {});
  ~PyramidBuilder();
  PyramidBuilder(const PyramidBuilder&) = delete;
  PyramidBuilder& operator=(const PyramidBuilder&) = delete;

  // The pyramid of `base` as far as it is built (file levels are ready at once), or null before
  // its first coarser level exists; schedules a build when none is under way.
  std::shared_ptr<const LevelPyramid> find_or_request(const std::shared_ptr<const core::Timepoint>& base);
  std::uint64_t built() const;
  // Streamed builds stopped because their timepoint was dropped (or the builder stopped).
  std::uint64_t cancelled() const;
  // Bytes of the levels built from streamed timepoints held now (<= streamed.kept_bytes).
  std::size_t streamed_bytes() const;

 private:
  struct Entry {
    std::weak_ptr<const core::Timepoint> base;
    std::shared_ptr<const LevelPyramid> pyramid;
    std::uint64_t last_use = 0;
    std::size_t streamed_bytes = 0;  // levels built from a streamed base
  };
  void run();
  // Builds the levels of a streamed `base` (released at once: a dropped timepoint stops the build).
  void build_streamed(std::shared_ptr<const core::Timepoint> base);
  void store(const std::shared_ptr<const core::Timepoint>& base, std::shared_ptr<const LevelPyramid> pyramid,
             std::size_t streamed_bytes = 0);

  const std::size_t max_pyramids_;
  const StreamedPyramidOptions streamed_;
  std::atomic<bool> stopping_{false};  // read between a streamed build's boxes, without the mutex
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::map<const core::Timepoint*, Entry> done_;
  std::weak_ptr<const core::Timepoint> pending_;
  const core::Timepoint* building_ = nullptr;
  std::uint64_t clock_ = 0;
  std::uint64_t built_ = 0;
  std::uint64_t cancelled_ = 0;
  bool stop_ = false;
  std::thread thread_;  // last: started after everything it uses
};

}  // namespace fluocast::render
