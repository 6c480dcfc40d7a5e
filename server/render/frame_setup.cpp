#include "render/frame_setup.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/trigonometric.hpp>

namespace fluocast::render {

namespace {
core::Error invalid(std::string message) { return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message)); }
}  // namespace

float luminance_factor(float l) { return l <= 1.0f ? l : 1.0f / std::max(2.0f - l, 1e-3f); }

namespace {
glm::vec3 tone_uniform(const core::ToneParams& t) {
  return {1.0f / t.gamma, luminance_factor(t.luminance), t.equalization};
}
}  // namespace

bool transparent_range(const GpuChannelTf& tf, float min_stored, float max_stored) {
  const float scale = tf.color_scale[3];
  auto scaled = [scale](float stored) { return std::clamp(scale * stored, 0.0f, 1.0f); };
  float lo_x = scaled(min_stored);
  float hi_x = scaled(max_stored);
  if (tf.window[3] > 0.5f) {
    const float flipped = 1.0f - hi_x;
    hi_x = 1.0f - lo_x;
    lo_x = flipped;
  }
  constexpr float kMargin = 1e-4f;  // filtering rounding on the GPU
  const float low = tf.window[0] - tf.window[2];
  const float high = tf.window[1] + tf.window[2];
  if (hi_x < low - kMargin || lo_x > high + kMargin) return true;
  return tf.boundary[3] < 0.5f && hi_x + kMargin <= tf.tone[0];
}

unsigned tf_specializations(const GpuChannelTf* channels, int count) {
  unsigned bits = kTfPlainWindow | kTfNoBoundary | kTfGammaOne | kTfAlphaPowerOne | kTfNoShading;
  for (int i = 0; i < count; ++i) {
    const GpuChannelTf& c = channels[i];
    // x is in [0, 1] (tf_scaled): with lo <= 0 and hi >= 1 no window test or soft edge applies.
    if (!(c.window[0] <= 0.0f && c.window[1] >= 1.0f && c.window[2] >= 0.0f && c.window[3] <= 0.5f)) bits &= ~kTfPlainWindow;
    if (!(c.boundary[3] <= 0.5f)) bits &= ~kTfNoBoundary;
    if (c.tone[2] != 1.0f) bits &= ~kTfGammaOne;
    if (c.tone[3] != 1.0f) bits &= ~kTfAlphaPowerOne;
    if (!(c.emission[2] <= 0.0f)) bits &= ~kTfNoShading;
  }
  return bits;
}

bool boundary_active(const core::ChannelParams& p) {
  return p.boundary_low > 0.0f || p.boundary_high != p.boundary_max;
}

GpuChannelTf pack_channel(const core::ChannelParams& p, double intensity_scale) {
  GpuChannelTf tf;
  tf.color_scale = {p.color.r, p.color.g, p.color.b, static_cast<float>(intensity_scale)};
  tf.window = {p.low_threshold, p.high_threshold, p.soft_threshold, p.invert ? 1.0f : 0.0f};
  tf.boundary = {p.boundary_low, p.boundary_high, p.boundary_max, boundary_active(p) ? 1.0f : 0.0f};
  tf.tone = {p.offset_low, p.offset_high, p.gamma, p.alpha_power};
  tf.emission = {p.luminance, p.alpha, p.shading ? p.shading_strength : 0.0f, p.shininess};
  return tf;
}

glm::vec3 selection_tint(glm::vec3 c) {
  const float hi = std::max({c.r, c.g, c.b});
  const float lo = std::min({c.r, c.g, c.b});
  float hue = 0.0f;  // in sixths of the circle
  if (hi > lo) {
    const float range = hi - lo;
    if (hi == c.r) {
      hue = std::fmod((c.g - c.b) / range + 6.0f, 6.0f);
    } else if (hi == c.g) {
      hue = (c.b - c.r) / range + 2.0f;
    } else {
      hue = (c.r - c.g) / range + 4.0f;
    }
  }
  const float opposite = std::fmod(hue + 3.0f, 6.0f);
  // Piecewise-linear HSV -> RGB at S = V = 1.
  auto component = [opposite](float n) {
    const float k = std::fmod(n + opposite, 6.0f);
    return 1.0f - std::clamp(std::min(k, 4.0f - k), 0.0f, 1.0f);
  };
  return {component(5.0f), component(3.0f), component(1.0f)};
}

void apply_overlays(FrameSetup& f, const std::vector<bool>& has_mask, std::uint64_t overlay_revision) {
  if (f.raw_channel >= 0) return;
  bool any = false;
  for (int c : f.cast_channels) any = any || (static_cast<std::size_t>(c) < has_mask.size() && has_mask[c]);
  if (!any) return;
  f.overlays = true;
  f.overlay_revision = overlay_revision;
  for (std::size_t i = 0; i < f.cast_channels.size(); ++i) {
    const int c = f.cast_channels[i];
    const bool masked = static_cast<std::size_t>(c) < has_mask.size() && has_mask[c] &&
                        f.mask_channels.size() < static_cast<std::size_t>(kMaxMasks);
    if (masked) f.mask_channels.push_back(c);
    f.mask_slot.push_back(masked ? static_cast<int>(f.mask_channels.size()) - 1 : -1);
    const auto& rgb = f.channel_block[i].color_scale;
    f.mask_tint.push_back(selection_tint(glm::vec3(rgb[0], rgb[1], rgb[2])));
  }
}

void apply_label_overlay(FrameSetup& f, int channel, std::uint32_t highlighted, bool mip_shaded,
                         std::uint64_t revision) {
  if (f.raw_channel >= 0) return;
  for (std::size_t i = 0; i < f.cast_channels.size(); ++i) {
    if (f.cast_channels[i] != channel) continue;
    if (!f.overlays) {
      // No selection masks this frame: every block channel untinted.
      f.overlays = true;
      for (std::size_t k = 0; k < f.cast_channels.size(); ++k) {
        f.mask_slot.push_back(-1);
        f.mask_tint.push_back(glm::vec3(0.0f));
      }
    }
    f.label_block = static_cast<int>(i);
    f.label_highlight = highlighted;
    f.label_mip_shaded = mip_shaded;
    f.overlay_revision = f.overlay_revision * 1000003u + revision;  // both contents count
    return;
  }
}

core::Result<FrameSetup> make_frame_setup(const core::Timepoint* timepoint, const core::Scene& scene, int width,
                                          int height, int raw_channel) {
  if (width <= 0 || height <= 0 || width > kMaxImageSize || height > kMaxImageSize) {
    return invalid("image size " + std::to_string(width) + "x" + std::to_string(height) + " is outside 1.." +
                   std::to_string(kMaxImageSize));
  }
  if (timepoint == nullptr || timepoint->channels.empty()) return invalid("the timepoint holds no channels");
  const auto& channels = timepoint->channels;
  if (scene.channels.size() != channels.size()) {
    return invalid("the scene has " + std::to_string(scene.channels.size()) + " channel settings for " +
                   std::to_string(channels.size()) + " channels");
  }
  const core::Volume* first = channels.front().get();
  for (std::size_t c = 0; c < channels.size(); ++c) {
    const core::Volume* v = channels[c].get();
    if (v == nullptr) return invalid("channel " + std::to_string(c) + " has no volume");
    const glm::ivec3 d = v->dims();
    if (d.x <= 0 || d.y <= 0 || d.z <= 0 || (!v->is_streamed() && v->byte_size() != v->voxel_count() * core::bytes_per_voxel(v->type()))) {
      return invalid("channel " + std::to_string(c) + " has an empty or inconsistent volume");
    }
    if (d != first->dims() || v->spacing_um() != first->spacing_um()) {
      return invalid("channel " + std::to_string(c) + " differs in size or voxel spacing from channel 0");
    }
    if (auto s = core::validate(scene.channels[c]); !s) return s.error();
  }
  if (auto s = core::validate(scene.view); !s) return s.error();
  if (auto s = core::validate_groups(scene.groups, static_cast<int>(channels.size())); !s) return s.error();
  const glm::dvec3 spacing = first->spacing_um();
  if (!(spacing.x > 0.0 && spacing.y > 0.0 && spacing.z > 0.0) || !std::isfinite(spacing.x + spacing.y + spacing.z)) {
    return invalid("voxel spacing must be positive and finite");
  }

  if (raw_channel >= static_cast<int>(channels.size())) {
    return invalid("raw projection of channel " + std::to_string(raw_channel) + ", but the timepoint has " +
                   std::to_string(channels.size()) + " channels");
  }
  FrameSetup f;
  f.raw_channel = raw_channel < 0 ? -1 : raw_channel;
  f.width = width;
  f.height = height;
  f.mip = scene.view.mode == core::RenderMode::kMip;
  const core::Camera& cam = scene.view.camera;
  f.perspective = cam.projection == core::Projection::kPerspective;
  f.eye = glm::vec3(cam.eye());
  f.right = glm::vec3(cam.right());
  f.up = glm::vec3(cam.up());
  f.forward = glm::vec3(cam.forward());
  const double aspect = static_cast<double>(width) / static_cast<double>(height);
  if (f.perspective) {
    const double tan_half = std::tan(glm::radians(cam.fov_y_deg) * 0.5);
    f.half_view = glm::vec2(static_cast<float>(tan_half * aspect), static_cast<float>(tan_half));
  } else {
    const double half_h = cam.ortho_height_um * 0.5;
    f.half_view = glm::vec2(static_cast<float>(half_h * aspect), static_cast<float>(half_h));
  }
  f.dims = first->dims();
  f.spacing = glm::vec3(spacing);
  const glm::dvec3 extent = glm::dvec3(f.dims) * spacing;
  f.extent = glm::vec3(extent);
  f.box_lo = glm::vec3(-extent * 0.5);
  f.box_hi = glm::vec3(extent * 0.5);
  const core::ClipParams& clip = scene.view.clip;
  f.clip_from_world = glm::mat3(glm::mat3_cast(glm::conjugate(glm::normalize(clip.rotation))));
  f.clip_lo = glm::vec3(-extent * 0.5 + glm::dvec3(clip.low) * extent);
  f.clip_hi = glm::vec3(-extent * 0.5 + glm::dvec3(clip.high) * extent);
  // Reference step (Δs₀ of SPEC §2): one voxel of the finest axis, so opacity per µm does not
  // change with the sample distance.
  const double finest = std::min({spacing.x, spacing.y, spacing.z});
  f.step_um = static_cast<float>(scene.view.sample_distance_voxels * finest);
  f.step_ratio = scene.view.sample_distance_voxels;
  const double diagonal = glm::length(extent);
  f.max_steps = static_cast<int>(std::min<double>(kMaxSteps, std::ceil(diagonal / f.step_um) + 1.0));
  f.background = scene.view.background;
  f.channel_mix = scene.view.channel_mix;
  f.colormap = f.mip ? static_cast<int>(scene.view.colormap) : 0;
  // A colormap shows one channel's values: one pass over that channel, whatever the mix mode.
  if (f.colormap != 0) f.channel_mix = core::ChannelMix::kDepth;
  f.view_tone = tone_uniform(scene.view.tone);
  f.depth_cue = scene.view.depth_cue;
  const double centre_depth = glm::dot(-cam.eye(), cam.forward());
  f.depth_range = glm::vec2(static_cast<float>(centre_depth - diagonal * 0.5), static_cast<float>(centre_depth + diagonal * 0.5));

  const bool shadow = scene.view.shadow_overlay > 0.0f;
  f.shading_overlay = f.mip ? scene.view.shading_overlay : 0.0f;
  f.shadow_overlay = scene.view.shadow_overlay;
  if (shadow) {
    const double a = glm::radians(static_cast<double>(scene.view.shadow_direction_deg));
    f.shadow_direction = glm::vec2(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)));
  }

  // Cast order follows the groups (SPEC §3): a group is emitted at its first member in channel
  // order, with its channels in the group's order; a channel in no group is a group of its own.
  const bool cast_all_at_once = f.channel_mix == core::ChannelMix::kDepth;
  std::array<bool, core::kMaxGroups> emitted{};
  auto add_channel = [&](int c) -> core::Status {
    const core::ChannelParams& p = scene.channels[static_cast<std::size_t>(c)];
    if (!p.visible || p.alpha <= 0.0f) {
      ++f.skipped_channels;
      return {};
    }
    if (static_cast<int>(f.cast_channels.size()) == kMaxChannels) {
      return core::make_error(core::ErrorCode::kUnsupported,
                              "more than " + std::to_string(kMaxChannels) + " visible channels in one view");
    }
    f.cast_channels.push_back(c);
    f.channel_block.push_back(pack_channel(p, channels[static_cast<std::size_t>(c)]->intensity_scale()));
    const bool shading = p.shading && p.shading_strength > 0.0f && !f.mip;
    if (boundary_active(p) || shading) f.gradients = true;
    return {};
  };
  for (std::size_t c = 0; c < channels.size(); ++c) {
    const int channel = static_cast<int>(c);
    const core::ChannelGroup* group = core::group_of(scene.groups, channel);
    const int first = static_cast<int>(f.cast_channels.size());
    GroupSetup g;
    if (group == nullptr) {
      if (auto s = add_channel(channel); !s) return s.error();
      if (static_cast<int>(f.cast_channels.size()) == first) continue;
      if (!cast_all_at_once) {
        g.first_layer = static_cast<int>(f.layers.size());
        g.layer_count = 1;
        f.layers.push_back(LayerSetup{first, 1, tone_uniform(scene.channels[c].tone)});
        f.groups.push_back(g);
      }
      continue;
    }
    const auto index = static_cast<std::size_t>(group - scene.groups.data());
    if (emitted[index]) continue;
    emitted[index] = true;
    for (int member : group->channels) {
      if (auto s = add_channel(member); !s) return s.error();
    }
    const int count = static_cast<int>(f.cast_channels.size()) - first;
    if (count == 0 || cast_all_at_once) continue;
    g.mix = group->mix;
    g.tone = tone_uniform(group->tone);
    g.first_layer = static_cast<int>(f.layers.size());
    if (group->mix == core::ChannelMix::kDepth) {
      f.layers.push_back(LayerSetup{first, count, glm::vec3(1.0f, 1.0f, 0.0f)});
    } else {
      for (int i = first; i < first + count; ++i) {
        const auto member = static_cast<std::size_t>(f.cast_channels[static_cast<std::size_t>(i)]);
        f.layers.push_back(LayerSetup{i, 1, tone_uniform(scene.channels[member].tone)});
      }
    }
    g.layer_count = static_cast<int>(f.layers.size()) - g.first_layer;
    f.groups.push_back(g);
  }
  if (cast_all_at_once && !f.cast_channels.empty()) {
    // View-level depth mode (and colormapped MIP): every visible channel in one ray loop.
    f.layers.push_back(LayerSetup{0, static_cast<int>(f.cast_channels.size()), glm::vec3(1.0f, 1.0f, 0.0f)});
    GroupSetup g;
    g.layer_count = 1;
    f.groups.push_back(g);
  }
  return f;
}

FrameSetup layer_signature(const FrameSetup& frame, int first, int count) {
  FrameSetup s = frame;
  s.channel_mix = core::ChannelMix::kDepth;
  s.layers = {};
  s.groups = {};
  s.view_tone = glm::vec3(1.0f, 1.0f, 0.0f);
  s.shading_overlay = 0.0f;
  s.shadow_overlay = 0.0f;
  s.shadow_direction = glm::vec2(0.0f);
  s.skipped_channels = 0;
  // A colour-mapped MIP layer holds the MIP value; the colormap is applied in 2D (compose pass).
  s.colormap = s.colormap != 0 ? 1 : 0;
  // The gradient variant only decides whether gradients can be computed; a channel that needs
  // none gives the same samples either way.
  s.gradients = false;
  // The background enters the cast only through depth cueing.
  if (s.depth_cue == 0.0f) s.background = glm::vec3(0.0f);
  s.cast_channels = {};
  s.channel_block = {};
  if (count < 0) {
    s.cast_channels = frame.cast_channels;
    s.channel_block = frame.channel_block;
    s.shading_overlay = 1.0f;  // marks the overlay pass apart from a layer of all channels
    return s;
  }
  for (int i = first; i < first + count; ++i) {
    s.cast_channels.push_back(frame.cast_channels[static_cast<std::size_t>(i)]);
    s.channel_block.push_back(frame.channel_block[static_cast<std::size_t>(i)]);
  }
  return s;
}

}  // namespace fluocast::render
