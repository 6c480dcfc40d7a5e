#include "segment/brush.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <glm/geometric.hpp>

#include "core/scene.hpp"

namespace fluocast::segment {

const char* brush_type_name(BrushType type) {
  switch (type) {
    case BrushType::kSelect: return "select";
    case BrushType::kAppend: return "append";
    case BrushType::kErase: return "erase";
    case BrushType::kDiffuse: return "diffuse";
  }
  return "select";
}

namespace {

core::Status check_range(const std::string& field, double value, double lo, double hi) {
  if (!std::isfinite(value) || value < lo || value > hi) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            field + " must be a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return {};
}

}  // namespace

core::Status validate(const BrushSettings& b) {
  if (auto s = check_range("brush.inner_radius_px", b.inner_radius_px, 0.5, kMaxRadiusPx); !s) return s;
  if (auto s = check_range("brush.outer_radius_px", b.outer_radius_px, 0.5, kMaxRadiusPx); !s) return s;
  if (b.outer_radius_px < b.inner_radius_px) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "brush.outer_radius_px must be >= inner_radius_px");
  }
  if (auto s = check_range("brush.seed_threshold", b.seed_threshold, 0.0, 1.0); !s) return s;
  if (auto s = check_range("brush.value_falloff", b.value_falloff, 0.0, 1.0); !s) return s;
  if (auto s = check_range("brush.edge_falloff", b.edge_falloff, 0.0, 100.0); !s) return s;
  if (auto s = check_range("brush.edge_threshold", b.edge_threshold, 0.0, 100.0); !s) return s;
  if (b.iterations < 0 || b.iterations > kMaxIterations) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            "brush.iterations must be in [0, " + std::to_string(kMaxIterations) + "]");
  }
  return {};
}

core::Status validate(const StrokeRequest& r) {
  if (auto s = validate(r.brush); !s) return s;
  if (r.viewport.width < 1 || r.viewport.height < 1 || r.viewport.width > kMaxViewportSide ||
      r.viewport.height > kMaxViewportSide) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            "viewport must be 1.." + std::to_string(kMaxViewportSide) + " pixels on each side");
  }
  if (r.points.empty()) return core::make_error(core::ErrorCode::kInvalidArgument, "stroke has no points");
  if (r.points.size() > kMaxStrokePoints) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            "stroke has more than " + std::to_string(kMaxStrokePoints) + " points");
  }
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    const auto& p = r.points[i];
    const std::string name = "stroke point " + std::to_string(i);
    // A little outside the view is allowed (a brush disk can hang over the edge).
    if (auto s = check_range(name + " x", p.position.x, -1.0, 2.0); !s) return s;
    if (auto s = check_range(name + " y", p.position.y, -1.0, 2.0); !s) return s;
    if (auto s = check_range(name + " pressure", p.pressure, 0.0, 1.0); !s) return s;
  }
  if (auto s = core::validate(r.camera); !s) return s;
  if (r.clip_planes.size() > kMaxClipPlanes) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "at most 6 clip planes");
  }
  for (std::size_t i = 0; i < r.clip_planes.size(); ++i) {
    const auto& c = r.clip_planes[i];
    const std::string name = "clip plane " + std::to_string(i);
    for (int k = 0; k < 3; ++k) {
      if (auto s = check_range(name + " normal", c.normal[k], -1e6, 1e6); !s) return s;
    }
    if (auto s = check_range(name + " offset", c.offset, -1e9, 1e9); !s) return s;
    if (!(glm::length(c.normal) > 1e-9)) {
      return core::make_error(core::ErrorCode::kInvalidArgument, name + " has a zero normal");
    }
  }
  if (r.weight_map) {
    const auto& w = *r.weight_map;
    if (w.width != r.viewport.width || w.height != r.viewport.height ||
        w.weights.size() != static_cast<std::size_t>(w.width) * static_cast<std::size_t>(w.height)) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "weight map must match the viewport size");
    }
    for (float v : w.weights) {
      if (!std::isfinite(v) || v < 0.0f || v > kMaxWeight) {
        return core::make_error(core::ErrorCode::kInvalidArgument, "weight map values must be finite, in [0, 64]");
      }
    }
  }
  return {};
}

double pressure_radius_factor(double pressure) { return std::clamp(2.0 * pressure, 0.1, 2.0); }

double stamp_radius_px(const BrushSettings& brush, double nominal_radius_px, double pressure) {
  return brush.pressure_scales_size ? nominal_radius_px * pressure_radius_factor(pressure) : nominal_radius_px;
}

}  // namespace fluocast::segment
