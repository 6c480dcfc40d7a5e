#pragma once
// Plain-data description of one paint stroke (SPEC §6): what the session hands the segment engine.
// No GL, no protobuf. Screen coordinates are normalized to the view: (0,0) is the top-left corner,
// (1,1) the bottom-right, y grows downwards (Pointer Events order, the image as the user sees it).
#include <cstdint>
#include <optional>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "core/camera.hpp"
#include "core/result.hpp"

namespace fluocast::segment {

enum class BrushType : std::uint8_t {
  kSelect,   // replace the selection: seeds in the inner disk, growth in the outer disk
  kAppend,   // add to the selection (the existing mask grows too)
  kErase,    // select as kSelect would, then subtract that from the mask
  kDiffuse,  // no new seeds: only grow the existing mask inside the stroke
};

const char* brush_type_name(BrushType type);

// FluoRender's brush knobs (SPEC §6), defaults in brackets. Falloffs are k² of eq. 4.9.
struct BrushSettings {
  double inner_radius_px = 10.0;   // r1: seeds come from inside it
  double outer_radius_px = 30.0;   // r2: growth is confined to it
  double seed_threshold = 0.0;     // τ: seeds need V > τ; also t₂ of the value stopping term g₂
  double value_falloff = 0.008;    // k₂² of g₂ (0 = hard stop below τ)
  double edge_falloff = 0.0;       // k₁² of g₁ on |∇V| (0 = edge detection off)
  double edge_threshold = 0.0;     // t₁ of g₁, |∇V| in normalized intensity per voxel
  bool three_sigma_cutoff = true;  // g = 0 beyond 3σ (distance > 2.12·k) instead of a long tail
  int iterations = 10;             // N, the minimum number of diffusion iterations
  bool scale_iterations_with_size = true;  // N grows so the front can cross the outer disk
  bool pressure_scales_size = true;        // radius × pressure_radius_factor(pressure)
};

struct StrokePoint {
  glm::dvec2 position{0.5};  // normalized viewport coordinates, see the file comment
  double pressure = 0.5;     // Pointer Events pressure in [0,1]; a mouse reports 0.5
};

struct Viewport {
  int width = 0;   // pixels of the rendered view the stroke was drawn on
  int height = 0;
};

// Keep the half space n·p + d >= 0 (p in world µm, dataset box centred at the origin). Six of them
// express SPEC §5's clip box, rotated or aligned to the view.
struct ClipPlane {
  glm::dvec3 normal{0.0, 0.0, 1.0};
  double offset = 0.0;
};

// Tone-mapping weight map (tone-mapped / raw brightness of the rendered view), row 0 at the top,
// the viewport's size. Projected with the stroke, it multiplies V (thesis §4.2, Fig. 4.9).
struct WeightMap {
  int width = 0;
  int height = 0;
  std::vector<float> weights;
};

struct StrokeRequest {
  BrushType type = BrushType::kSelect;
  BrushSettings brush;
  std::vector<StrokePoint> points;
  Viewport viewport;
  core::Camera camera;
  std::vector<ClipPlane> clip_planes;
  std::optional<WeightMap> weight_map;
};

// Limits that keep one stroke's cost bounded; requests beyond them are errors, not clamps.
inline constexpr int kMaxViewportSide = 8192;
inline constexpr std::size_t kMaxStrokePoints = 10000;
inline constexpr double kMaxRadiusPx = 2048.0;
inline constexpr int kMaxIterations = 1000;
inline constexpr std::size_t kMaxClipPlanes = 6;
inline constexpr double kMaxWeight = 64.0;

// Every field finite and in range, r1 <= r2, weight map matching the viewport.
core::Status validate(const BrushSettings& brush);
core::Status validate(const StrokeRequest& request);

// A mouse's 0.5 gives the nominal radius; a pen spans 0.1x..2x of it.
double pressure_radius_factor(double pressure);
// Radius of one stamp in pixels, pressure applied when the brush asks for it.
double stamp_radius_px(const BrushSettings& brush, double nominal_radius_px, double pressure);

}  // namespace fluocast::segment
