#pragma once
// Adaptive quality (DESIGN.md "Adaptive quality"): while input arrives a session renders the
// interactive tier at a resolution scale chosen so that render + encode time meets a frame-time
// budget; after an idle delay it renders the still tier at full resolution and high JPEG quality.
// Model: frame time grows with the pixel count, i.e. with scale^2, so the scale that meets the
// budget is scale_used * sqrt(budget / measured). Estimates are smoothed and the scale moves only
// when the estimate leaves a hysteresis band, so the image size does not flicker.
#include <chrono>

#include "core/result.hpp"
#include "stream/jpeg_encoder.hpp"

namespace fluocast::stream {

enum class QualityTier : std::uint8_t { kInteractive, kStill };

struct QualitySettings {
  double frame_budget_ms = 33.0;
  std::chrono::milliseconds still_delay{150};
  bool tier_switching = true;  // false: every frame is a still
  EncodeParams interactive{70, Subsampling::k420};
  EncodeParams still{95, Subsampling::k444};
  double min_scale = 0.25;
  // Interactive frames also step this much farther along each ray (fewer samples per pixel).
  double interactive_step_factor = 2.0;
};

core::Status validate(const QualitySettings& settings);

class ResolutionController {
 public:
  explicit ResolutionController(double min_scale = 0.25) : min_scale_(min_scale) {}

  // Scale (0, 1] for the next interactive frame.
  double scale() const { return scale_; }
  // Feeds the measured time of an interactive frame rendered at `scale_used`.
  void record(double frame_ms, double scale_used, double budget_ms);
  void reset() {
    scale_ = 1.0;
    estimate_ = 1.0;
  }

 private:
  double min_scale_;
  double scale_ = 1.0;
  double estimate_ = 1.0;  // smoothed scale that would meet the budget
};

}  // namespace fluocast::stream
