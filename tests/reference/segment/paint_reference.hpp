#pragma once
// CPU twin of the segment engine's GPU passes (server/segment, shaders/segment), in double
// precision where it matters: the transfer function (SPEC §2, mirroring shaders/transfer_function.glsl
// line by line), the voxel → pixel projection, the stopping function (eq. 4.9 with FluoRender's
// knobs), Jacobi morphological diffusion (eq. 4.8) and the brush combinations. Storage follows the
// GPU's: g on the u16 grid, the mask on the u8 grid, rounded to nearest (ties up).
// Also the "straightforward multithreaded CPU implementation" the benchmarks compare against.
#include <cstdint>
#include <functional>
#include <vector>

#include "core/scene.hpp"
#include "core/volume.hpp"
#include "segment/brush.hpp"
#include "segment/brush_engine.hpp"

namespace fluocast::reference {

// SPEC §2 steps 1-4 for one sample: stored normalized value → x → t.
double tf_scaled(const core::ChannelParams& tf, double intensity_scale, double stored);
double tf_value(const core::ChannelParams& tf, double x, double gradient_um);
// eq. 4.9 as configured by the brush; V ≤ 0 (transparent) → 0.
double stopping(const segment::BrushSettings& brush, double value, double gradient_voxel);

// Per-voxel inputs of the diffusion: g (u16 grid) and the seed flags, over the whole volume.
struct DiffusionField {
  glm::ivec3 dims{0};
  std::vector<std::uint16_t> stop;   // g · 65535
  std::vector<std::uint8_t> seed;    // 1 = seed (inner region and V > τ)
};

// The seed pass of a stroke (projection, clipping, raster lookup, weights, TF, g, seeds).
DiffusionField stroke_field(const core::Volume& channel, const core::ChannelParams& tf,
                            const segment::StrokeRequest& request);
// The seed pass of batch growth: every unclipped voxel is outer; no seeds from values.
DiffusionField growth_field(const core::Volume& channel, const core::ChannelParams& tf,
                            const segment::SeedGrowthRequest& request);

struct DiffusionRun {
  int iterations = 0;             // iterations run (stops early at a fixed point)
  bool converged = false;
  std::vector<std::size_t> changed_per_iteration;
};

// `iterations` Jacobi iterations of eq. 4.8 on `mask` (u8, in place), g from `field`. threads > 1
// splits z slabs over std::threads. `observer` (optional) sees the mask after every iteration.
DiffusionRun diffuse(core::Volume& mask, const DiffusionField& field, int iterations, int threads = 1,
                     const std::function<void(const core::Volume&)>& observer = {});

struct TwinOutcome {
  core::Volume mask;  // the channel's mask after the stroke
  DiffusionRun run;
};

// A whole stroke as the engine does it. Errors (invalid request) as the engine reports them.
core::Result<TwinOutcome> paint_stroke(const core::Volume& channel, const core::ChannelParams& tf,
                                       const segment::StrokeRequest& request, const core::Volume& mask_before,
                                       int threads = 1, const std::function<void(const core::Volume&)>& observer = {});
core::Result<TwinOutcome> grow_from_seeds(const core::Volume& channel, const core::ChannelParams& tf,
                                          const segment::SeedGrowthRequest& request, int threads = 1);

}  // namespace fluocast::reference
