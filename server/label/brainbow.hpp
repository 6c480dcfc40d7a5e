#pragma once
// Synthetic Brainbow (thesis §5.2, SPEC §7) on the CPU: shuffled initial IDs, then merge passes of
// Alg. 5.4 (a voxel takes the largest ID in its 3×3×3 neighbourhood when M > noise) with the size
// constraint of Alg. 5.5 (voxels whose component had more than `size_limit` voxels when the pass
// began stay fixed).
//
// Deviation from the thesis, on purpose: the thesis updates IDs in place in a GPU framebuffer
// feedback loop, which is nondeterministic. Here every iteration reads one ID buffer and writes the
// other (synchronous, "ping-pong"), so a seed reproduces a run bit for bit on any GPU and on the CPU,
// and IDs travel exactly one voxel per iteration in every direction. (An in-place parity-ordered
// variant was tried: deterministic too, but its direction-dependent speed shifted cell boundaries;
// on the touching-cells test scene mean IoU fell from 0.90 to 0.66.) The GPU job does the same.
#include <cstdint>
#include <span>
#include <vector>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "label/feature_measure.hpp"
#include "label/id_shuffle.hpp"
#include "label/label_volume.hpp"

namespace fluocast::label {

struct MergePass {
  MeasureParams measure;
  int iterations = 200;
  // 0: no constraint (Alg. 5.4). > 0: Alg. 5.5's B = "component larger than size_limit voxels".
  std::uint64_t size_limit = 0;
  // Iterations between recounts of the component sizes behind B. 0 (default, as in Alg. 5.5):
  // sizes from the start of the pass, so the fragments of pass 1 never count as large while they
  // merge among themselves. > 0: recount every n iterations (slower; small fragments that grow
  // past the limit then freeze too, which on the test scenes hurt: two-cell IoU 0.99 → 0.65).
  int size_recount_interval = 0;
};

struct BrainbowParams {
  std::uint32_t seed = 1;
  // Voxels with normalized intensity below this are background (ID 0) and never receive an ID.
  float foreground_threshold = 0.1f;
  std::vector<MergePass> passes;
};

// The thesis' two-pass setting of Fig. 5.7: σ = 0.5 × 200, then σ = 1.0 × 200 with size 100.
std::vector<MergePass> thesis_brainbow_passes();
// The cell setting of Fig. 5.14 (cell measure, 50 then 15 iterations with size 30).
std::vector<MergePass> thesis_cell_passes();
// The default for tracking (and the live "tracking" preset): whole cells whether they are solid,
// dim or textured. Fig. 5.14's k1 = 0.01/0.1 around t1 = 1 all but stops merging in any voxel
// darker than the brightest value (a solid blob at 80 % brightness fragmented into hundreds of
// pieces); here a strict pass with k1 = 0.2 separates cells at their dips, a permissive pass
// (k1 = 1) with a size constraint fills them, and 6 steps of plain propagation with size 20 let
// left-over rim fragments join their cell. Checked on solid, dim and noisy moving cells
// (tests/unit/label/tracking_preset_test.cpp).
std::vector<MergePass> tracking_passes();

constexpr int kMaxIterationsPerPass = 100000;
constexpr std::size_t kMaxPasses = 16;

core::Status validate(const BrainbowParams& params);

// Shuffled IDs (Alg. 5.3) where intensity ≥ threshold, 0 elsewhere.
core::Result<LabelVolume> initial_ids(std::span<const float> intensity, glm::ivec3 dims, glm::dvec3 spacing_um,
                                      float foreground_threshold);

// Alg. 5.5's B travels in the IDs: during a size-constrained pass the IDs of components larger than
// the limit carry this bit (shuffled IDs use at most 30 bits). A voxel with a marked ID is fixed,
// and because marked IDs compare larger than every unmarked one, the neighbourhood maximum prefers
// a large component's ID: the fragments between two cells join the adjacent cell instead of the
// cell with the larger ID winning them all (Fig. 5.6d). No per-neighbour size lookup is needed.
inline constexpr std::uint32_t kLargeIdMark = 0x80000000u;

// Voxels per ID (marks ignored), indexed by the ID's origin voxel (IDs are shuffled grid
// positions, so one entry per voxel: no hash map and no N-sized table). GLSL twin: count.comp.glsl.
std::vector<std::uint32_t> count_ids(const LabelVolume& ids, const ShuffleGrid& grid);
inline std::size_t origin_index(const ShuffleGrid& grid, std::uint32_t id) {
  const glm::ivec3 o = grid.origin_of(id & ~kLargeIdMark);
  const glm::ivec3 d = grid.dims();
  return (static_cast<std::size_t>(o.z) * d.y + o.y) * d.x + o.x;
}
// Clears all marks, counts, and marks the IDs with more than limit voxels (mark.comp.glsl).
void mark_large_ids(LabelVolume& ids, const ShuffleGrid& grid, std::uint64_t limit);
void strip_large_marks(LabelVolume& ids);

// One synchronous iteration: reads source, writes every voxel of target (resized to match).
// Voxels whose ID is marked stay fixed. Returns the number of voxels that changed.
std::uint64_t merge_iteration(const LabelVolume& source, LabelVolume& target, std::span<const float> measure,
                              std::uint32_t seed, std::uint32_t iteration);

// A resumable job: step() runs a bounded slice of iterations so a caller can interleave it with
// other work, report progress and cancel by simply not calling it again.
class BrainbowCpu {
 public:
  static core::Result<BrainbowCpu> create(const core::Volume& volume, BrainbowParams params);
  static core::Result<BrainbowCpu> create(std::vector<float> intensity, glm::ivec3 dims, glm::dvec3 spacing_um,
                                          BrainbowParams params);

  JobProgress step(int max_iterations);
  JobProgress progress() const;
  // The current IDs (marks of a running size-constrained pass removed).
  LabelVolume labels() const;
  LabelVolume take_labels();

 private:
  BrainbowCpu(std::vector<float> intensity, ShuffleGrid grid, BrainbowParams params, LabelVolume ids);
  void begin_pass();

  std::vector<float> intensity_;
  ShuffleGrid grid_;
  BrainbowParams params_;
  LabelVolume ids_;
  LabelVolume scratch_;
  std::vector<float> measure_;
  std::size_t pass_ = 0;
  int pass_iteration_ = 0;
  int since_recount_ = 0;
  int done_ = 0;
  int total_ = 0;
  bool pass_ready_ = false;
};

// Whole run; on_progress is called after every slice of `slice_iterations` (false → kCancelled).
core::Result<LabelVolume> run_brainbow_cpu(const core::Volume& volume, const BrainbowParams& params,
                                           const ProgressCallback& on_progress = {}, int slice_iterations = 10);

}  // namespace fluocast::label
