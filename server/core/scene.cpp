#include "core/scene.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace fluocast::core {

namespace {
Status check_range(const char* field, double value, double lo, double hi) {
  if (!std::isfinite(value) || value < lo || value > hi) {
    return make_error(ErrorCode::kInvalidArgument, std::string(field) + " must be a number in [" +
                                                       std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return {};
}
}  // namespace

#define FLUOCAST_CHECK(field, lo, hi)                               \
  if (auto s = check_range(#field, (field), (lo), (hi)); !s) return s

Status validate(const ChannelParams& p) {
  FLUOCAST_CHECK(p.color.r, 0.0, 1.0);
  FLUOCAST_CHECK(p.color.g, 0.0, 1.0);
  FLUOCAST_CHECK(p.color.b, 0.0, 1.0);
  FLUOCAST_CHECK(p.low_threshold, 0.0, 1.0);
  FLUOCAST_CHECK(p.high_threshold, 0.0, 1.0);
  FLUOCAST_CHECK(p.soft_threshold, 0.0, 1.0);
  FLUOCAST_CHECK(p.boundary_low, 0.0, 10.0);
  FLUOCAST_CHECK(p.boundary_high, 0.0, 10.0);
  FLUOCAST_CHECK(p.boundary_max, 0.0, 10.0);
  FLUOCAST_CHECK(p.offset_low, 0.0, 1.0);
  FLUOCAST_CHECK(p.offset_high, 0.0, 1.0);
  FLUOCAST_CHECK(p.gamma, 0.01, 100.0);
  FLUOCAST_CHECK(p.alpha_power, 0.1, 10.0);
  FLUOCAST_CHECK(p.luminance, 0.0, 100.0);
  FLUOCAST_CHECK(p.alpha, 0.0, 1.0);
  FLUOCAST_CHECK(p.shading_strength, 0.0, 1.0);
  FLUOCAST_CHECK(p.shininess, 0.0, 1000.0);
  if (auto s = validate(p.tone); !s) return s;
  if (p.low_threshold > p.high_threshold) {
    return make_error(ErrorCode::kInvalidArgument, "low_threshold must not exceed high_threshold");
  }
  return {};
}

Status validate(const Camera& c) {
  for (int i = 0; i < 3; ++i) FLUOCAST_CHECK(c.target[i], -1e9, 1e9);
  for (int i = 0; i < 4; ++i) FLUOCAST_CHECK(c.orientation[i], -1.0001, 1.0001);
  const double norm = std::sqrt(c.orientation.w * c.orientation.w + c.orientation.x * c.orientation.x +
                                c.orientation.y * c.orientation.y + c.orientation.z * c.orientation.z);
  if (std::abs(norm - 1.0) > 1e-3) {
    return make_error(ErrorCode::kInvalidArgument, "camera orientation must be a unit quaternion");
  }
  FLUOCAST_CHECK(c.distance, 1e-6, 1e9);
  FLUOCAST_CHECK(c.fov_y_deg, 1.0, 170.0);
  FLUOCAST_CHECK(c.ortho_height_um, 1e-6, 1e9);
  return {};
}

Status validate(const ViewParams& v) {
  FLUOCAST_CHECK(v.sample_distance_voxels, 0.05, 10.0);
  FLUOCAST_CHECK(v.background.r, 0.0, 1.0);
  FLUOCAST_CHECK(v.background.g, 0.0, 1.0);
  FLUOCAST_CHECK(v.background.b, 0.0, 1.0);
  FLUOCAST_CHECK(v.depth_cue, 0.0, 1.0);
  FLUOCAST_CHECK(v.shading_overlay, 0.0, 1.0);
  FLUOCAST_CHECK(v.shadow_overlay, 0.0, 1.0);
  FLUOCAST_CHECK(v.shadow_direction_deg, -360.0, 360.0);
  if (auto s = validate(v.clip); !s) return s;
  if (auto s = validate(v.tone); !s) return s;
  if (static_cast<int>(v.colormap) > static_cast<int>(Colormap::kMonochrome)) {
    return make_error(ErrorCode::kInvalidArgument, "unknown colormap");
  }
  if (static_cast<int>(v.channel_mix) > static_cast<int>(ChannelMix::kLayered) ||
      static_cast<int>(v.mode) > static_cast<int>(RenderMode::kMip)) {
    return make_error(ErrorCode::kInvalidArgument, "unknown render or channel mode");
  }
  return validate(v.camera);
}

Status validate(const ToneParams& t) {
  FLUOCAST_CHECK(t.gamma, 0.05, 20.0);
  FLUOCAST_CHECK(t.luminance, 0.0, 1.99);  // f(L) = 1/(2 - L) grows without bound as L -> 2
  FLUOCAST_CHECK(t.equalization, 0.0, 1.0);
  return {};
}

Status validate(const PlaybackParams& p) {
  FLUOCAST_CHECK(p.fps, 0.1, 60.0);
  return {};
}

Status validate(const ClipParams& c) {
  for (int i = 0; i < 3; ++i) {
    FLUOCAST_CHECK(c.low[i], 0.0, 1.0);
    FLUOCAST_CHECK(c.high[i], 0.0, 1.0);
    if (c.low[i] > c.high[i]) return make_error(ErrorCode::kInvalidArgument, "clip low plane must not exceed the high plane");
  }
  for (int i = 0; i < 4; ++i) FLUOCAST_CHECK(c.rotation[i], -1.0001, 1.0001);
  const double norm = std::sqrt(c.rotation.w * c.rotation.w + c.rotation.x * c.rotation.x + c.rotation.y * c.rotation.y +
                                c.rotation.z * c.rotation.z);
  if (std::abs(norm - 1.0) > 1e-3) return make_error(ErrorCode::kInvalidArgument, "clip rotation must be a unit quaternion");
  return {};
}

#undef FLUOCAST_CHECK

int view_count(ViewLayout layout) {
  switch (layout) {
    case ViewLayout::kSingle: return 1;
    case ViewLayout::kSideBySide: return 2;
    case ViewLayout::kQuad: return 4;
  }
  return 1;
}

ViewTile view_tile(ViewLayout layout, int index, int width, int height) {
  const int left = layout == ViewLayout::kSingle ? width : width / 2;
  const int top = layout == ViewLayout::kQuad ? height / 2 : height;  // rows of the upper tiles
  const int column = layout == ViewLayout::kSingle ? 0 : index % 2;
  const int row = layout == ViewLayout::kQuad ? index / 2 : 0;     // 0 = upper
  ViewTile t;
  t.x = column == 0 ? 0 : left;
  t.width = column == 0 ? left : width - left;
  t.height = row == 0 ? top : height - top;
  t.y = row == 0 ? height - top : 0;
  return t;
}

int view_at_pixel(ViewLayout layout, int width, int height, int x, int y_from_top) {
  const int column = layout != ViewLayout::kSingle && x >= width / 2 ? 1 : 0;
  const int row = layout == ViewLayout::kQuad && y_from_top >= height / 2 ? 1 : 0;
  return row * 2 + column;
}

const ViewParams& view_params(const Scene& scene, int index) {
  return index <= 0 ? scene.view : scene.extra_views[static_cast<std::size_t>(index - 1)];
}
ViewParams& view_params(Scene& scene, int index) {
  return index <= 0 ? scene.view : scene.extra_views[static_cast<std::size_t>(index - 1)];
}

Status validate_views(const Scene& scene) {
  if (static_cast<int>(scene.layout) > static_cast<int>(ViewLayout::kQuad)) {
    return make_error(ErrorCode::kInvalidArgument, "view layout is unknown");
  }
  if (static_cast<int>(scene.extra_views.size()) != view_count(scene.layout) - 1) {
    return make_error(ErrorCode::kInvalidArgument, "the view layout needs " + std::to_string(view_count(scene.layout)) +
                                                       " views, the scene has " + std::to_string(scene.extra_views.size() + 1));
  }
  for (const auto& v : scene.extra_views) {
    if (auto s = validate(v); !s) return s;
  }
  return {};
}

Status validate_groups(const std::vector<ChannelGroup>& groups, int channel_count) {
  if (groups.size() > static_cast<std::size_t>(kMaxGroups)) {
    return make_error(ErrorCode::kInvalidArgument, "at most " + std::to_string(kMaxGroups) + " channel groups");
  }
  std::vector<bool> used(static_cast<std::size_t>(std::max(channel_count, 0)), false);
  for (const auto& g : groups) {
    if (g.name.size() > 64) return make_error(ErrorCode::kInvalidArgument, "group names are at most 64 bytes");
    if (static_cast<int>(g.mix) > static_cast<int>(ChannelMix::kLayered)) {
      return make_error(ErrorCode::kInvalidArgument, "group mode is unknown");
    }
    if ((g.sync & ~static_cast<std::uint32_t>(kSyncAll)) != 0) {
      return make_error(ErrorCode::kInvalidArgument, "group sync holds unknown fields");
    }
    if (auto s = validate(g.tone); !s) return s;
    for (int c : g.channels) {
      if (c < 0 || c >= channel_count) {
        return make_error(ErrorCode::kInvalidArgument, "group channel " + std::to_string(c) + " does not exist");
      }
      if (used[static_cast<std::size_t>(c)]) {
        return make_error(ErrorCode::kInvalidArgument, "channel " + std::to_string(c) + " is in more than one group");
      }
      used[static_cast<std::size_t>(c)] = true;
    }
  }
  return {};
}

const ChannelGroup* group_of(const std::vector<ChannelGroup>& groups, int channel) {
  for (const auto& g : groups) {
    for (int c : g.channels) {
      if (c == channel) return &g;
    }
  }
  return nullptr;
}

namespace {
void copy_synced(std::uint32_t sync, const ChannelParams& from, ChannelParams& to) {
  if (sync & kSyncThreshold) {
    to.low_threshold = from.low_threshold;
    to.high_threshold = from.high_threshold;
    to.soft_threshold = from.soft_threshold;
  }
  if (sync & kSyncBoundary) {
    to.boundary_low = from.boundary_low;
    to.boundary_high = from.boundary_high;
    to.boundary_max = from.boundary_max;
  }
  if (sync & kSyncOffsets) {
    to.offset_low = from.offset_low;
    to.offset_high = from.offset_high;
  }
  if (sync & kSyncGamma) to.gamma = from.gamma;
  if (sync & kSyncAlphaPower) to.alpha_power = from.alpha_power;
  if (sync & kSyncLuminance) to.luminance = from.luminance;
  if (sync & kSyncAlpha) to.alpha = from.alpha;
  if (sync & kSyncShading) {
    to.shading = from.shading;
    to.shading_strength = from.shading_strength;
    to.shininess = from.shininess;
  }
  if (sync & kSyncTone) to.tone = from.tone;
  if (sync & kSyncInvert) to.invert = from.invert;
  if (sync & kSyncVisible) to.visible = from.visible;
}
}  // namespace

std::vector<int> apply_channel_params(Scene& scene, int channel, const ChannelParams& params) {
  std::vector<int> changed;
  if (channel < 0 || channel >= static_cast<int>(scene.channels.size())) return changed;
  scene.channels[static_cast<std::size_t>(channel)] = params;
  changed.push_back(channel);
  const ChannelGroup* group = group_of(scene.groups, channel);
  if (group == nullptr || group->sync == 0) return changed;
  for (int c : group->channels) {
    if (c == channel) continue;
    ChannelParams& other = scene.channels[static_cast<std::size_t>(c)];
    ChannelParams updated = other;
    copy_synced(group->sync, params, updated);
    // The copied fields may break the member's own invariants (low > high): keep it then.
    if (!validate(updated)) continue;
    other = updated;
    changed.push_back(c);
  }
  return changed;
}

}  // namespace fluocast::core
