#pragma once
// Plain data shared by every label algorithm: a 32-bit ID volume (0 = background) and the
// normalized intensities the measures read. No GL, no protobuf: the session and the renderer
// translate these to their own types.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::label {

// x-fastest like core::Volume; ids.size() == dims.x*dims.y*dims.z.
struct LabelVolume {
  glm::ivec3 dims{0};
  glm::dvec3 spacing_um{1.0};
  std::vector<std::uint32_t> ids;

  LabelVolume() = default;
  LabelVolume(glm::ivec3 d, glm::dvec3 spacing) : dims(d), spacing_um(spacing), ids(voxel_count_of(d), 0u) {}

  static std::size_t voxel_count_of(glm::ivec3 d) {
    return static_cast<std::size_t>(d.x) * static_cast<std::size_t>(d.y) * static_cast<std::size_t>(d.z);
  }
  std::size_t voxel_count() const { return voxel_count_of(dims); }
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * static_cast<std::size_t>(dims.y) + static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(dims.x) + static_cast<std::size_t>(x);
  }
  std::uint32_t at(int x, int y, int z) const { return ids[index(x, y, z)]; }
};

// Dims positive, storage matching dims, spacing finite and positive.
core::Status validate(const LabelVolume& labels);
// Checks a core::Volume the same way (non-empty, storage present, spacing sane).
core::Status validate_volume(const core::Volume& volume);

// Intensities in [0,1] by the true data range (SPEC §1: u8/255, u16/max, f32/max), so 12-bit data
// is not dark and the thesis' parameters (t1 = 1.0, σ = 0.5) mean the same for every type.
// NaN/Inf become 0. Errors on an invalid volume.
core::Result<std::vector<float>> normalized_intensity(const core::Volume& volume);
// 1 / the scale normalized_intensity divides by: 1/255 for u8, 1 / the finite maximum for u16 and
// f32 (a streamed channel's from its open-time survey, so nothing is read); 0 for an all-zero one.
double intensity_inverse_scale(const core::Volume& volume);
// One storage value normalized as normalized_intensity does (f32: non-finite or negative → 0, ≤ 1).
inline float normalized_value(double value, double inverse_scale, bool is_float) {
  if (!is_float) return static_cast<float>(value * inverse_scale);
  return std::isfinite(value) && value > 0.0 ? static_cast<float>(std::min(1.0, value * inverse_scale)) : 0.0f;
}

// Job progress for work done in slices on the render thread or in a batch command.
struct JobProgress {
  int iterations_done = 0;
  int iterations_total = 0;
  int pass = 0;         // 0-based pass the next iteration belongs to
  bool finished = false;
  double fraction() const {
    return iterations_total > 0 ? static_cast<double>(iterations_done) / iterations_total : 1.0;
  }
};
// Called between slices; returning false cancels the job (the call then returns kCancelled).
using ProgressCallback = std::function<bool(const JobProgress&)>;

}  // namespace fluocast::label
