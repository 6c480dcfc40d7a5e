#pragma once
// Everything the volume pass needs for one frame, computed from a job on the CPU as plain data
// (no GL): validated sizes, the camera basis, the ray step, and the per-channel transfer-function
// block in std140 layout. Unit-tested without a GL context.
#include <array>
#include <cstdint>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/scene.hpp"

namespace fluocast::render {

inline constexpr int kMaxChannels = 8;        // channels ray cast together (MAX_CHANNELS in GLSL)
inline constexpr int kMaxImageSize = 8192;    // per side
inline constexpr int kMaxSteps = 16384;       // per ray
inline constexpr int kMaxMasks = 4;           // channels with a selection tint per pass (MAX_MASKS in GLSL)

// std140 image of `ChannelTf` in shaders/transfer_function.glsl (five vec4, stride 80 bytes).
struct GpuChannelTf {
  std::array<float, 4> color_scale{};
  std::array<float, 4> window{};
  std::array<float, 4> boundary{};
  std::array<float, 4> tone{};
  std::array<float, 4> emission{};
  bool operator==(const GpuChannelTf&) const = default;
};
static_assert(sizeof(GpuChannelTf) == 80);

// A vector with fixed capacity and no heap storage: frame set-ups are built for every job, so they
// must not allocate (STYLE.md: no per-frame allocations on hot paths).
template <typename T, std::size_t N>
class FixedVector {
 public:
  void push_back(const T& value) { items_[size_++] = value; }  // callers check capacity first
  void set(std::size_t i, const T& value) { items_[i] = value; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const T& operator[](std::size_t i) const { return items_[i]; }
  const T* data() const { return items_.data(); }
  const T* begin() const { return items_.data(); }
  const T* end() const { return items_.data() + size_; }
  bool operator==(const FixedVector& other) const {
    if (size_ != other.size_) return false;
    for (std::size_t i = 0; i < size_; ++i) {
      if (!(items_[i] == other.items_[i])) return false;
    }
    return true;
  }

 private:
  std::array<T, N> items_{};
  std::size_t size_ = 0;
};

// SPEC §3/§4 pass structure of a frame. A layer is one ray-cast pass over block channels
// [first, first + count) into its own float image, then tone-mapped (`tone`: 1/gamma, f(L),
// equalization) and blended into its group's image; each group image is tone-mapped and blended
// into the view image with the view-level mode; the view image gets the view tone and overlays.
struct LayerSetup {
  int first = 0;
  int count = 0;
  glm::vec3 tone{1.0f, 1.0f, 0.0f};
  bool operator==(const LayerSetup&) const = default;
};
struct GroupSetup {
  core::ChannelMix mix = core::ChannelMix::kDepth;  // how its layers combine (depth: one layer)
  glm::vec3 tone{1.0f, 1.0f, 0.0f};
  int first_layer = 0;
  int layer_count = 0;
  bool operator==(const GroupSetup&) const = default;
};

inline bool tone_is_identity(glm::vec3 tone) { return tone.x == 1.0f && tone.y == 1.0f && tone.z == 0.0f; }

struct FrameSetup {
  int width = 0;
  int height = 0;
  bool mip = false;
  bool perspective = false;
  glm::vec3 eye{0.0f};
  glm::vec3 right{1, 0, 0};
  glm::vec3 up{0, 1, 0};
  glm::vec3 forward{0, 0, -1};
  glm::vec2 half_view{1.0f};
  glm::vec3 extent{0.0f};   // box size in µm, centred at the origin
  glm::vec3 box_lo{0.0f};
  glm::vec3 box_hi{0.0f};
  glm::mat3 clip_from_world{1.0f};  // inverse rotation of the clipping plane set
  glm::vec3 clip_lo{0.0f};          // clipping planes in the plane set's frame (µm)
  glm::vec3 clip_hi{0.0f};
  glm::vec3 spacing{1.0f};
  glm::ivec3 dims{0};
  float step_um = 0.0f;
  float step_ratio = 1.0f;
  int max_steps = 0;
  glm::vec3 background{0.0f};
  float depth_cue = 0.0f;
  glm::vec2 depth_range{0.0f, 1.0f};
  core::ChannelMix channel_mix = core::ChannelMix::kDepth;  // view level: how group images combine
  FixedVector<LayerSetup, kMaxChannels> layers;
  FixedVector<GroupSetup, kMaxChannels> groups;
  glm::vec3 view_tone{1.0f, 1.0f, 0.0f};  // view-level 2D tone: 1/gamma, f(L), equalization
  float shading_overlay = 0.0f;           // SPEC §4 overlays (see core::ViewParams)
  float shadow_overlay = 0.0f;
  glm::vec2 shadow_direction{0.0f};       // unit vector toward the light, image plane
  bool needs_aux() const { return (mip && shading_overlay > 0.0f) || shadow_overlay > 0.0f; }
  bool gradients = false;               // some cast channel needs gradients
  int raw_channel = -1;                 // >= 0: raw maximum projection of this timepoint channel
  int colormap = 0;                     // core::Colormap, MIP only
  FixedVector<int, kMaxChannels> cast_channels;  // timepoint channel indices, in block order
  FixedVector<GpuChannelTf, kMaxChannels> channel_block;
  int skipped_channels = 0;             // hidden or fully transparent
  // Overlays (SPEC §6 selection tint), filled by apply_overlays: per cast channel the mask slot
  // (-1 none) and the tint colour; `overlays` selects the shader variant. `overlay_revision`
  // changes whenever an overlay's content does, so an equal set-up still means an equal image.
  bool overlays = false;
  FixedVector<int, kMaxChannels> mask_slot;
  FixedVector<glm::vec3, kMaxChannels> mask_tint;
  FixedVector<int, kMaxMasks> mask_channels;  // timepoint channel of each mask slot
  std::uint64_t overlay_revision = 0;
  // Labels (SPEC §7, issue #8), filled by apply_label_overlay: the block channel drawn in label
  // colours x its intensity (-1 none; implies `overlays`), the highlighted ID (0 none: others are
  // dimmed otherwise) and MIP + shading (the maximum along the ray, shaded by its gradient).
  int label_block = -1;
  std::uint32_t label_highlight = 0;
  bool label_mip_shaded = false;
  // Everything the image depends on besides the volume data, so equal set-ups of the same
  // timepoint give equal images (the render thread reuses the previous frame then).
  bool operator==(const FrameSetup&) const = default;
};

// The part of `frame` a ray-cast layer image depends on, as a comparable FrameSetup: the 2D
// fields (tones, groups, overlays, mix) are neutral and the channel lists hold only block channels
// [first, first + count). Two frames whose signatures for a layer are equal (same timepoint) give
// the same layer image, so a 2D-only change reruns only the 2D passes (RenderStats::layers_reused).
// count < 0: every cast channel (the overlay pass).
FrameSetup layer_signature(const FrameSetup& frame, int first, int count);

// The transfer-function parameters of one channel in shader layout (scale: Volume::intensity_scale()).
GpuChannelTf pack_channel(const core::ChannelParams& params, double intensity_scale);
// True when the transfer function is 0 for every stored value in [min_stored, max_stored] (SPEC §2
// order: the window test comes first; at or below o_low t is 0 too unless boundary extraction may
// raise x). Used per brick for empty-space skipping; conservative by a small margin.
bool transparent_range(const GpuChannelTf& tf, float min_stored, float max_stored);

// Ray-caster specializations (shaders/transfer_function.glsl TF_* defines): a bit is set when every
// channel of `channels` has that feature off, so the shader may leave its code out without changing
// a single result (llvmpipe pays for every feature's code at every sample otherwise).
enum TfSpecialization : unsigned {
  kTfPlainWindow = 1u << 0,    // thresholds 0 and 1 (any soft width), not inverted
  kTfNoBoundary = 1u << 1,     // boundary extraction off
  kTfGammaOne = 1u << 2,       // 3D gamma 1
  kTfAlphaPowerOne = 1u << 3,  // alpha power 1
  kTfNoShading = 1u << 4,      // shading off
};
inline constexpr int kTfSpecializationBits = 5;
unsigned tf_specializations(const GpuChannelTf* channels, int count);

// SPEC §4 luminance factor f(L) = L for L <= 1, 1/(2 - L) above.
float luminance_factor(float luminance);

// True when the SPEC §2 boundary term is not the identity (so gradients are needed).
bool boundary_active(const core::ChannelParams& params);

// FluoRender's selection colour for a channel colour: the opposite hue at full saturation and
// value (a grey channel has hue 0 and gets cyan).
glm::vec3 selection_tint(glm::vec3 channel_color);

// Marks the cast channels whose timepoint channel has a selection mask (`has_mask[c]`, indexed by
// timepoint channel) with a mask slot and tint; at most kMaxMasks per frame (later ones are drawn
// untinted). No mask at all leaves `frame` as it was (same variant, same image).
void apply_overlays(FrameSetup& frame, const std::vector<bool>& has_mask, std::uint64_t overlay_revision);

// Draws timepoint channel `channel` in label colours when it is cast (else leaves `frame` as it
// was). `revision` must change whenever the label volume or its colours do.
void apply_label_overlay(FrameSetup& frame, int channel, std::uint32_t highlighted, bool mip_shaded,
                         std::uint64_t revision);
// How much a non-highlighted label is dimmed while one is highlighted (shader and twins).
inline constexpr float kLabelDimming = 0.25f;

// Checks the job (sizes, channels, parameters) and derives the frame set-up, or a clear error.
core::Result<FrameSetup> make_frame_setup(const core::Timepoint* timepoint, const core::Scene& scene, int width,
                                          int height, int raw_channel = -1);

}  // namespace fluocast::render
