#pragma once
// The plain C++ view of a session's scene: what the renderer needs, no protobuf, no GL.
// Parameter names and defaults follow SPEC.md §2 (FluoRender's knobs); session/ translates the
// protocol's Scene message to and from this struct and validates every field.
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "core/camera.hpp"
#include "core/result.hpp"

namespace fluocast::core {

enum class RenderMode : std::uint8_t { kDvr, kMip };

// SPEC §3 multichannel modes: depth = all channels in one ray loop, blended per step; composite =
// each channel cast alone, images added; layered = each channel cast alone, images stacked "over"
// in channel order (later channels on top).
enum class ChannelMix : std::uint8_t { kDepth, kComposite, kLayered };

// SPEC §4 2D tone mapping of a float image: c_out = (c^(1/gamma)) * f(luminance), with
// f(L) = L for L <= 1 and 1/(2 - L) above (L < 2).
struct ToneParams {
  float gamma = 1.0f;
  float luminance = 1.0f;
};

// SPEC §2, per channel. All values are on the normalized intensity axis x = scale * r in [0,1].
struct ChannelParams {
  bool visible = true;
  glm::vec3 color{1.0f};
  bool invert = false;
  float low_threshold = 0.0f;    // threshold window [low, high]
  float high_threshold = 1.0f;
  float soft_threshold = 0.0f;   // soft edge width w
  float boundary_low = 0.0f;     // boundary extraction on gradient magnitude (identity at defaults)
  float boundary_high = 0.5f;
  float boundary_max = 0.5f;
  float offset_low = 0.0f;       // saturation ("min-max") offsets
  float offset_high = 1.0f;
  float gamma = 1.0f;            // 3D gamma
  float alpha_power = 1.0f;      // a = t^p (2 in "transparent" mode)
  float luminance = 1.0f;
  float alpha = 1.0f;            // channel alpha slider
  bool shading = false;
  float shading_strength = 0.5f;
  float shininess = 10.0f;
  ToneParams tone;  // per-channel 2D pass (composite and layered modes, where each channel has an image)
};

// SPEC §5 clipping: six axis-aligned planes given as fractions of the dataset box per axis
// (0 = the low face, 1 = the high face), optionally rotated as a set about the box centre
// ("align to view" copies the camera orientation). One-slice mode = two opposite planes one
// voxel apart.
struct ClipParams {
  glm::vec3 low{0.0f};
  glm::vec3 high{1.0f};
  glm::dquat rotation{1, 0, 0, 0};  // plane-set-to-world rotation
};

// SPEC §4 colour-mapped MIP (MIP mode only): the first visible channel's MIP value through a map.
enum class Colormap : std::uint8_t { kNone, kRainbow, kHot, kCool, kDiverging, kMonochrome };

struct ViewParams {
  RenderMode mode = RenderMode::kDvr;
  float sample_distance_voxels = 0.5f;  // step along the ray, in voxels of the finest axis
  glm::vec3 background{0.0f};
  float depth_cue = 0.0f;               // fog strength, 0 = off
  Camera camera;
  ClipParams clip;
  ChannelMix channel_mix = ChannelMix::kDepth;
  ToneParams tone;  // view-level 2D pass
  Colormap colormap = Colormap::kNone;

};

struct Scene {
  std::uint64_t revision = 0;
  int timepoint = 0;
  std::vector<ChannelParams> channels;
  ViewParams view;
};

// Checks ranges and finiteness of every field (NaN or out of range -> kInvalidArgument naming the
// field). The session calls it before applying a change, so a bad message leaves the scene as it was.
Status validate(const ChannelParams& params);
Status validate(const ViewParams& params);
Status validate(const Camera& camera);
Status validate(const ClipParams& clip);
Status validate(const ToneParams& tone);

}  // namespace fluocast::core
