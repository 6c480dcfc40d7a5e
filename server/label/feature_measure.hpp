#pragma once
// The feature measure M ∈ [0,1] that gates ID merging (Alg. 5.4): the chance a voxel takes its
// neighbourhood's maximum ID in one iteration. Computed once per pass from the intensities.
// GLSL twin: shaders/label/measure.comp.glsl (same clamped central differences, same stencil).
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"

namespace fluocast::label {

enum class MeasureKind : std::uint8_t {
  kGradient,  // eq. 5.1: M = exp(−|∇S|²/σ²)
  kCell,      // eqs. 5.2–5.5: M = m₁·m₂·m₃·m₄ (§5.3.1)
  kConstant,  // M = 1: plain ID propagation, i.e. connected-component labeling
};

// Defaults: the thesis' second-pass settings for cells (Fig. 5.14).
struct CellMeasureParams {
  float t1 = 1.0f;   // scalar threshold of m₁ (below it the Gaussian falloff applies)
  float k1 = 0.1f;   // m₁ falloff width
  float k2 = 0.7f;   // m₂ width on the absolute deviation
  float t3 = 0.0f;   // gradient magnitude below which m₃ = 1
  float k3 = 0.4f;   // m₃ falloff width
  float k4 = 0.7f;   // m₄ width on the gradient direction variance
};

struct MeasureParams {
  MeasureKind kind = MeasureKind::kGradient;
  float sigma = 0.5f;  // eq. 5.1
  CellMeasureParams cell;
};

core::Status validate(const MeasureParams& params);

// The anisotropic 5×5×3 voxelized ellipsoid of §5.3.1 (radii 2.5, 2.5, 1.5 voxels): 39 offsets,
// in z, y, x order. Integer test 36dx² + 36dy² + 100dz² ≤ 225 so CPU and GPU agree exactly.
std::span<const glm::ivec3> cell_stencil();

// Central differences (voxel units) with coordinates clamped at the borders; 3 floats per voxel.
std::vector<float> gradients(std::span<const float> intensity, glm::ivec3 dims);

// The measure per voxel. Errors on bad parameters or a size mismatch.
core::Result<std::vector<float>> compute_measure(std::span<const float> intensity, glm::ivec3 dims,
                                                 const MeasureParams& params);

}  // namespace fluocast::label
