#include "tracking_series.hpp"

#include <algorithm>
#include <cmath>

#include <glm/common.hpp>

#include "label/selection_components.hpp"

namespace fluocast::label::reference {

namespace {

struct Ball {
  glm::dvec3 centre;  // fractions of the volume
  double radius;      // fraction of the smaller of x and y
};

// The story: A moves right; B splits at t2; C and D merge at t2; E is born at t1; F dies after t1.
std::vector<Ball> balls_at(int t) {
  std::vector<Ball> balls;
  balls.push_back({{0.12 + 0.05 * t, 0.25, 0.5}, 0.07});  // A
  if (t < 2) {
    balls.push_back({{0.62, 0.25, 0.5}, 0.10});  // B whole
  } else {
    balls.push_back({{0.54, 0.25, 0.5}, 0.06});  // B's halves, apart
    balls.push_back({{0.72, 0.25, 0.5}, 0.06});
  }
  if (t < 2) {
    balls.push_back({{0.20, 0.72, 0.5}, 0.07});  // C
    balls.push_back({{0.44, 0.72, 0.5}, 0.07});  // D
  } else {
    balls.push_back({{0.32, 0.72, 0.5}, 0.13});  // C + D
  }
  if (t >= 1) balls.push_back({{0.80, 0.72, 0.3}, 0.05});  // E
  if (t <= 1) balls.push_back({{0.85, 0.50, 0.7}, 0.05});  // F
  return balls;
}

}  // namespace

core::Volume event_series_timepoint(glm::ivec3 dims, int t) {
  core::Volume v(dims, core::DataType::kU8, {0.5, 0.5, 1.0});
  auto data = v.as<std::uint8_t>();
  const double scale = std::min(dims.x, dims.y);
  // z is squashed: balls are flatter in z (anisotropic confocal voxels), at least 3 planes thick.
  const double z_scale = std::max(dims.z / 2.0, 4.0) / scale;
  for (const Ball& b : balls_at(t)) {
    const glm::dvec3 c = b.centre * glm::dvec3(dims);
    const double r = b.radius * scale;
    const double rz = std::max(r * z_scale, 1.5);
    const glm::ivec3 lo = glm::max(glm::ivec3(glm::floor(c - glm::dvec3(r, r, rz))), glm::ivec3(0));
    const glm::ivec3 hi = glm::min(glm::ivec3(glm::ceil(c + glm::dvec3(r, r, rz))), dims - 1);
    for (int z = lo.z; z <= hi.z; ++z)
      for (int y = lo.y; y <= hi.y; ++y)
        for (int x = lo.x; x <= hi.x; ++x) {
          const glm::dvec3 d = (glm::dvec3(x, y, z) + 0.5 - c) / glm::dvec3(r, r, rz);
          if (d.x * d.x + d.y * d.y + d.z * d.z <= 1.0) data[v.index(x, y, z)] = 200;
        }
  }
  v.compute_range();
  return v;
}

SparseLabeller threshold_labeller(float threshold) {
  return [threshold](const std::shared_ptr<const core::Volume>& channel,
                     const std::function<bool(double)>& progress) -> core::Result<SparseLabels> {
    ThresholdComponentOptions options;
    options.progress = progress;
    auto computed = threshold_components(*channel, threshold, options);
    if (!computed) {
      // No voxel at the threshold: a timepoint without cells.
      if (computed.error().code == core::ErrorCode::kNotFound) return no_labels(channel->dims(), options.max_label_bytes);
      return computed.error();
    }
    return SparseLabels{std::move(computed->sparse), std::move(computed->table)};
  };
}

}  // namespace fluocast::label::reference
