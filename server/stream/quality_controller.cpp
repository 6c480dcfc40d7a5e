#include "stream/quality_controller.hpp"

#include <algorithm>
#include <cmath>

namespace fluocast::stream {

namespace {
constexpr double kSmoothing = 0.5;     // weight of the newest estimate
constexpr double kHysteresis = 0.08;   // relative change needed before the scale moves
}  // namespace

core::Status validate(const QualitySettings& s) {
  auto bad = [](const char* what) { return core::make_error(core::ErrorCode::kInvalidArgument, what); };
  if (!std::isfinite(s.frame_budget_ms) || s.frame_budget_ms < 1.0 || s.frame_budget_ms > 10000.0) {
    return bad("frame budget must be in [1, 10000] ms");
  }
  if (s.still_delay.count() < 0 || s.still_delay.count() > 60000) return bad("still delay must be in [0, 60000] ms");
  if (s.interactive.quality < 1 || s.interactive.quality > 100 || s.still.quality < 1 || s.still.quality > 100) {
    return bad("JPEG quality must be in [1, 100]");
  }
  if (!std::isfinite(s.min_scale) || s.min_scale < 0.05 || s.min_scale > 1.0) return bad("min scale must be in [0.05, 1]");
  if (!std::isfinite(s.interactive_step_factor) || s.interactive_step_factor < 1.0 || s.interactive_step_factor > 8.0) {
    return bad("interactive step factor must be in [1, 8]");
  }
  return {};
}

void ResolutionController::record(double frame_ms, double scale_used, double budget_ms) {
  if (!std::isfinite(frame_ms) || frame_ms <= 0.0 || !(scale_used > 0.0) || !(budget_ms > 0.0)) return;
  const double wanted = std::clamp(scale_used * std::sqrt(budget_ms / frame_ms), min_scale_, 1.0);
  // Average the estimates (one slow frame must not halve the picture), move only past the
  // hysteresis band, and land exactly on a bound once the estimates sit there.
  estimate_ = kSmoothing * wanted + (1.0 - kSmoothing) * estimate_;
  const bool at_bound = wanted == 1.0 || wanted == min_scale_;
  if (std::abs(estimate_ - scale_) > kHysteresis * scale_) {
    scale_ = estimate_;
  } else if (at_bound && std::abs(estimate_ - wanted) <= kHysteresis * wanted) {
    scale_ = wanted;
  }
}

}  // namespace fluocast::stream
