#include "label/brainbow.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "label/noise.hpp"

namespace fluocast::label {

std::vector<MergePass> thesis_brainbow_passes() {
  MergePass first;
  first.measure.kind = MeasureKind::kGradient;
  first.measure.sigma = 0.5f;
  first.iterations = 200;
  MergePass second = first;
  second.measure.sigma = 1.0f;
  second.size_limit = 100;
  return {first, second};
}

std::vector<MergePass> thesis_cell_passes() {
  MergePass first;
  first.measure.kind = MeasureKind::kCell;
  first.measure.cell = {1.0f, 0.01f, 0.07f, 0.0f, 0.04f, 0.07f};
  first.iterations = 50;
  MergePass second;
  second.measure.kind = MeasureKind::kCell;
  second.measure.cell = {1.0f, 0.1f, 0.7f, 0.0f, 0.4f, 0.7f};
  second.iterations = 15;
  second.size_limit = 30;
  return {first, second};
}

std::vector<MergePass> tracking_passes() {
  MergePass strict;
  strict.measure.kind = MeasureKind::kCell;
  strict.measure.cell = {1.0f, 0.2f, 0.7f, 0.0f, 0.4f, 0.7f};
  strict.iterations = 60;
  MergePass fill = strict;
  fill.measure.cell.k1 = 1.0f;
  fill.iterations = 100;
  fill.size_limit = 60;
  // Rim voxels of bright solid blobs have a tiny M (steep gradient, m3·m4 ≈ 0.01) and stay
  // singletons through both passes; plain propagation with the size constraint lets every
  // fragment of at most 20 voxels join the adjacent cell (marked IDs outrank) in a few steps.
  MergePass absorb;
  absorb.measure.kind = MeasureKind::kConstant;
  absorb.iterations = 6;
  absorb.size_limit = 20;
  return {strict, fill, absorb};
}

core::Status validate(const BrainbowParams& p) {
  if (!std::isfinite(p.foreground_threshold) || p.foreground_threshold < 0.0f || p.foreground_threshold > 1.0f) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "foreground threshold must be in [0, 1]");
  }
  if (p.passes.empty()) return core::make_error(core::ErrorCode::kInvalidArgument, "Brainbow needs at least one pass");
  if (p.passes.size() > kMaxPasses) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "at most " + std::to_string(kMaxPasses) + " passes");
  }
  for (std::size_t i = 0; i < p.passes.size(); ++i) {
    const auto& pass = p.passes[i];
    if (pass.size_recount_interval < 0) {
      return core::make_error(core::ErrorCode::kInvalidArgument,
                              "pass " + std::to_string(i + 1) + ": size recount interval must be ≥ 0");
    }
    if (pass.iterations < 0 || pass.iterations > kMaxIterationsPerPass) {
      return core::make_error(core::ErrorCode::kInvalidArgument,
                              "pass " + std::to_string(i + 1) + ": iterations must be in [0, " +
                                  std::to_string(kMaxIterationsPerPass) + "]");
    }
    if (auto s = validate(pass.measure); !s) {
      return core::make_error(s.error().code, "pass " + std::to_string(i + 1) + ": " + s.error().message);
    }
  }
  return {};
}

core::Result<LabelVolume> initial_ids(std::span<const float> intensity, glm::ivec3 dims, glm::dvec3 spacing_um,
                                      float threshold) {
  auto grid = ShuffleGrid::create(dims);
  if (!grid) return grid.error();
  LabelVolume ids(dims, spacing_um);
  if (auto s = validate(ids); !s) return s.error();
  if (intensity.size() != ids.voxel_count()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "intensity size does not match dims");
  }
  std::size_t i = 0;
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x, ++i)
        if (intensity[i] >= threshold) ids.ids[i] = grid->id_at({x, y, z});
  return ids;
}

std::vector<std::uint32_t> count_ids(const LabelVolume& ids, const ShuffleGrid& grid) {
  std::vector<std::uint32_t> counts(ids.voxel_count(), 0u);
  for (auto id : ids.ids)
    if (id != 0) ++counts[origin_index(grid, id)];
  return counts;
}

void strip_large_marks(LabelVolume& ids) {
  for (auto& id : ids.ids) id &= ~kLargeIdMark;
}

void mark_large_ids(LabelVolume& ids, const ShuffleGrid& grid, std::uint64_t limit) {
  strip_large_marks(ids);
  const auto counts = count_ids(ids, grid);
  for (auto& id : ids.ids)
    if (id != 0 && counts[origin_index(grid, id)] > limit) id |= kLargeIdMark;
}

std::uint64_t merge_iteration(const LabelVolume& source, LabelVolume& target, std::span<const float> measure,
                              std::uint32_t seed, std::uint32_t iteration) {
  const glm::ivec3 d = source.dims;
  target.dims = d;
  target.spacing_um = source.spacing_um;
  target.ids.resize(source.ids.size());
  const std::uint32_t* ids = source.ids.data();
  std::uint32_t* out = target.ids.data();
  const std::size_t sy = static_cast<std::size_t>(d.x), sz = sy * static_cast<std::size_t>(d.y);
  std::uint64_t changed = 0;
  std::size_t i = 0;
  for (int z = 0; z < d.z; ++z) {
    const int z0 = std::max(z - 1, 0), z1 = std::min(z + 1, d.z - 1);
    for (int y = 0; y < d.y; ++y) {
      const int y0 = std::max(y - 1, 0), y1 = std::min(y + 1, d.y - 1);
      for (int x = 0; x < d.x; ++x, ++i) {
        const std::uint32_t own = ids[i];
        out[i] = own;
        if (own == 0 || (own & kLargeIdMark) != 0) continue;
        if (!(measure[i] > noise4(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y),
                                  static_cast<std::uint32_t>(z), iteration, seed))) {
          continue;
        }
        const int x0 = std::max(x - 1, 0), x1 = std::min(x + 1, d.x - 1);
        std::uint32_t best = own;
        for (int zz = z0; zz <= z1; ++zz)
          for (int yy = y0; yy <= y1; ++yy) {
            const std::uint32_t* row = ids + zz * sz + yy * sy;
            for (int xx = x0; xx <= x1; ++xx) best = std::max(best, row[xx]);
          }
        if (best != own) {
          out[i] = best;
          ++changed;
        }
      }
    }
  }
  return changed;
}

BrainbowCpu::BrainbowCpu(std::vector<float> intensity, ShuffleGrid grid, BrainbowParams params, LabelVolume ids)
    : intensity_(std::move(intensity)), grid_(grid), params_(std::move(params)), ids_(std::move(ids)) {
  for (const auto& p : params_.passes) total_ += p.iterations;
}

core::Result<BrainbowCpu> BrainbowCpu::create(const core::Volume& volume, BrainbowParams params) {
  auto intensity = normalized_intensity(volume);
  if (!intensity) return intensity.error();
  return create(std::move(*intensity), volume.dims(), volume.spacing_um(), std::move(params));
}

core::Result<BrainbowCpu> BrainbowCpu::create(std::vector<float> intensity, glm::ivec3 dims, glm::dvec3 spacing_um,
                                              BrainbowParams params) {
  if (auto s = validate(params); !s) return s.error();
  auto grid = ShuffleGrid::create(dims);
  if (!grid) return grid.error();
  auto ids = initial_ids(intensity, dims, spacing_um, params.foreground_threshold);
  if (!ids) return ids.error();
  return BrainbowCpu(std::move(intensity), *grid, std::move(params), std::move(*ids));
}

void BrainbowCpu::begin_pass() {
  const MergePass& pass = params_.passes[pass_];
  measure_ = std::move(compute_measure(intensity_, ids_.dims, pass.measure).value());  // validated in create()
  if (pass.size_limit > 0) mark_large_ids(ids_, grid_, pass.size_limit);
  since_recount_ = 0;
  pass_ready_ = true;
}

LabelVolume BrainbowCpu::labels() const {
  LabelVolume out = ids_;
  strip_large_marks(out);
  return out;
}

LabelVolume BrainbowCpu::take_labels() {
  strip_large_marks(ids_);
  return std::move(ids_);
}

JobProgress BrainbowCpu::progress() const {
  JobProgress p;
  p.iterations_done = done_;
  p.iterations_total = total_;
  p.pass = static_cast<int>(std::min(pass_, params_.passes.size() - 1));
  p.finished = pass_ >= params_.passes.size();
  return p;
}

JobProgress BrainbowCpu::step(int max_iterations) {
  int budget = std::max(max_iterations, 1);
  while (pass_ < params_.passes.size() && budget > 0) {
    const MergePass& pass = params_.passes[pass_];
    if (pass_iteration_ >= pass.iterations) {
      if (pass.size_limit > 0) strip_large_marks(ids_);
      ++pass_;
      pass_iteration_ = 0;
      pass_ready_ = false;
      continue;
    }
    if (!pass_ready_) begin_pass();
    if (pass.size_limit > 0 && pass.size_recount_interval > 0 && since_recount_ >= pass.size_recount_interval) {
      mark_large_ids(ids_, grid_, pass.size_limit);
      since_recount_ = 0;
    }
    ++since_recount_;
    merge_iteration(ids_, scratch_, measure_, params_.seed, static_cast<std::uint32_t>(done_));
    std::swap(ids_, scratch_);
    ++pass_iteration_;
    ++done_;
    --budget;
  }
  // Skip trailing zero-iteration passes so `finished` is exact.
  while (pass_ < params_.passes.size() && pass_iteration_ >= params_.passes[pass_].iterations) {
    if (params_.passes[pass_].size_limit > 0) strip_large_marks(ids_);
    ++pass_;
    pass_iteration_ = 0;
    pass_ready_ = false;
  }
  return progress();
}

core::Result<LabelVolume> run_brainbow_cpu(const core::Volume& volume, const BrainbowParams& params,
                                           const ProgressCallback& on_progress, int slice_iterations) {
  auto job = BrainbowCpu::create(volume, params);
  if (!job) return job.error();
  while (true) {
    const JobProgress p = job->step(slice_iterations);
    if (on_progress && !on_progress(p)) {
      return core::make_error(core::ErrorCode::kCancelled, "Brainbow cancelled");
    }
    if (p.finished) break;
  }
  return job->take_labels();
}

}  // namespace fluocast::label
