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
// Scale-space equalization (blend t in [0,1], 0 = off) runs in the same pass: c_eq = sum_i v_i c / c_i
// over a low-pass pyramid, then a Reinhard-style compression, each blended by t (render/README.md).
struct ToneParams {
  float gamma = 1.0f;
  float luminance = 1.0f;
  float equalization = 0.0f;
  bool operator==(const ToneParams&) const = default;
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
  // SPEC §4 overlays on the view image, modulating brightness only: the shading overlay (MIP only)
  // multiplies in the shading of a separate DVR pass; the shadow overlay darkens pixels whose
  // opacity-weighted depth lies behind the blurred depth of the neighbourhood toward the light.
  float shading_overlay = 0.0f;     // strength in [0,1], 0 = off
  float shadow_overlay = 0.0f;      // strength in [0,1], 0 = off
  float shadow_direction_deg = 135.0f;  // direction toward the light in the image plane (0 = +x, 90 = +y)
};

// SPEC §3 parameter families a group can keep in sync (bit flags of ChannelGroup::sync).
enum SyncField : std::uint32_t {
  kSyncThreshold = 1u << 0,  // low/high/soft threshold
  kSyncBoundary = 1u << 1,   // boundary extraction
  kSyncOffsets = 1u << 2,    // saturation offsets
  kSyncGamma = 1u << 3,      // 3D gamma
  kSyncAlphaPower = 1u << 4,
  kSyncLuminance = 1u << 5,
  kSyncAlpha = 1u << 6,
  kSyncShading = 1u << 7,    // shading on/off, strength, shininess
  kSyncTone = 1u << 8,       // the channel's 2D tone mapping
  kSyncInvert = 1u << 9,
  kSyncVisible = 1u << 10,
  kSyncAll = (1u << 11) - 1,
};

// SPEC §3 groups: any channels with their own multichannel mode and 2D tone; group images
// combine with the view-level mode (ViewParams::channel_mix). A channel in no group forms a group
// of its own, so a scene without groups renders exactly as channels combined by the view mode.
// In view-level depth mode every visible channel is cast in one ray loop (groups then only sync).
struct ChannelGroup {
  std::string name;
  std::vector<int> channels;  // channel indices, in layer order (later on top)
  ChannelMix mix = ChannelMix::kDepth;
  ToneParams tone;
  std::uint32_t sync = 0;     // SyncField bits: a change to one member's synced fields applies to all
  bool operator==(const ChannelGroup&) const = default;
};
inline constexpr int kMaxGroups = 8;

// Time series playback: while playing, the session advances `timepoint` at `fps` (0.1..60),
// wrapping to 0 after the last timepoint when `loop`, else stopping there.
struct PlaybackParams {
  bool playing = false;
  float fps = 10.0f;
  bool loop = true;
};

// SPEC §3 several views per session, tiled into the one streamed frame: one view, two side by
// side (view 0 left), or 2 x 2 (views 0 1 on top, 2 3 below). Each view has its own ViewParams
// (mode, camera, projection, ...); with camera sync a camera change of any view moves them all.
enum class ViewLayout : std::uint8_t { kSingle, kSideBySide, kQuad };
constexpr int kMaxViews = 4;
int view_count(ViewLayout layout);
// A view's rectangle in a width x height frame, in pixels with y from the bottom (GL order).
struct ViewTile {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
};
ViewTile view_tile(ViewLayout layout, int index, int width, int height);
// The view under pixel (x, y_from_top) of a width x height frame (how clients route pointer input).
int view_at_pixel(ViewLayout layout, int width, int height, int x, int y_from_top);

struct Scene {
  std::uint64_t revision = 0;
  int timepoint = 0;
  std::vector<ChannelParams> channels;
  ViewParams view;
  std::vector<ChannelGroup> groups;
  PlaybackParams playback;
  ViewLayout layout = ViewLayout::kSingle;
  bool camera_sync = false;
  std::vector<ViewParams> extra_views;  // views 1.. (view_count(layout) - 1 of them); view 0 is `view`
};

// View `index` of the scene (0 = scene.view); callers check index < view_count(scene.layout).
const ViewParams& view_params(const Scene& scene, int index);
ViewParams& view_params(Scene& scene, int index);
// Layout, extra view count and every extra view.
Status validate_views(const Scene& scene);

// Checks ranges and finiteness of every field (NaN or out of range -> kInvalidArgument naming the
// field). The session calls it before applying a change, so a bad message leaves the scene as it was.
Status validate(const ChannelParams& params);
Status validate(const ViewParams& params);
Status validate(const Camera& camera);
Status validate(const ClipParams& clip);
Status validate(const ToneParams& tone);
// Groups against `channel_count` channels: indices in range, no channel in two groups, at most
// kMaxGroups groups, names at most 64 bytes, known mix modes and sync bits.
Status validate_groups(const std::vector<ChannelGroup>& groups, int channel_count);

// The group holding `channel`, or nullptr.
const ChannelGroup* group_of(const std::vector<ChannelGroup>& groups, int channel);
// Replaces channel `channel`'s parameters with `params` and copies the fields its group syncs to
// the group's other members (SPEC §3 parameter sync). Returns the channels that changed.
std::vector<int> apply_channel_params(Scene& scene, int channel, const ChannelParams& params);
Status validate(const PlaybackParams& playback);

}  // namespace fluocast::core
