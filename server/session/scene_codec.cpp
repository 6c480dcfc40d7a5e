#include "session/scene_codec.hpp"

#include "core/volume.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;

namespace {

glm::vec3 color_from_proto(const v1::Color& c) { return {c.r(), c.g(), c.b()}; }

void color_to_proto(const glm::vec3& c, v1::Color* out) {
  out->set_r(c.r);
  out->set_g(c.g);
  out->set_b(c.b);
}

}  // namespace

core::ToneParams tone_from_proto(const v1::ToneParams& m) { return {m.gamma(), m.luminance(), m.equalization()}; }

void tone_to_proto(const core::ToneParams& t, v1::ToneParams* out) {
  out->set_gamma(t.gamma);
  out->set_luminance(t.luminance);
  out->set_equalization(t.equalization);
}

namespace {
core::Result<core::ChannelMix> mix_from_proto(v1::ChannelMix mix, core::ChannelMix current, const char* what) {
  switch (mix) {
    case v1::CHANNEL_MIX_UNSPECIFIED: return current;
    case v1::CHANNEL_MIX_DEPTH: return core::ChannelMix::kDepth;
    case v1::CHANNEL_MIX_COMPOSITE: return core::ChannelMix::kComposite;
    case v1::CHANNEL_MIX_LAYERED: return core::ChannelMix::kLayered;
    default: return core::make_error(core::ErrorCode::kInvalidArgument, std::string(what) + " is unknown");
  }
}
v1::ChannelMix mix_to_proto(core::ChannelMix mix) {
  return mix == core::ChannelMix::kComposite ? v1::CHANNEL_MIX_COMPOSITE
         : mix == core::ChannelMix::kLayered ? v1::CHANNEL_MIX_LAYERED
                                             : v1::CHANNEL_MIX_DEPTH;
}
}  // namespace

core::Result<std::vector<core::ChannelGroup>> groups_from_proto(
    const google::protobuf::RepeatedPtrField<v1::ChannelGroup>& groups, int channel_count) {
  std::vector<core::ChannelGroup> out;
  if (groups.size() > core::kMaxGroups) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "at most " + std::to_string(core::kMaxGroups) + " channel groups");
  }
  for (const auto& g : groups) {
    core::ChannelGroup group;
    group.name = g.name();
    if (g.channels_size() > channel_count) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "a group lists more channels than the dataset has");
    }
    for (std::uint32_t c : g.channels()) {
      // Checked as int by validate_groups; huge values must not wrap into range.
      group.channels.push_back(c > static_cast<std::uint32_t>(channel_count) ? channel_count : static_cast<int>(c));
    }
    auto mix = mix_from_proto(g.mix(), core::ChannelMix::kDepth, "group mode");
    if (!mix) return mix.error();
    group.mix = *mix;
    if (g.has_tone()) group.tone = tone_from_proto(g.tone());
    group.sync = g.sync();
    out.push_back(std::move(group));
  }
  if (auto status = core::validate_groups(out, channel_count); !status) return status.error();
  return out;
}

void groups_to_proto(const std::vector<core::ChannelGroup>& groups, google::protobuf::RepeatedPtrField<v1::ChannelGroup>* out) {
  out->Clear();
  for (const auto& g : groups) {
    auto* m = out->Add();
    m->set_name(g.name);
    for (int c : g.channels) m->add_channels(static_cast<std::uint32_t>(c));
    m->set_mix(mix_to_proto(g.mix));
    tone_to_proto(g.tone, m->mutable_tone());
    m->set_sync(g.sync);
  }
}

core::Result<core::Camera> camera_from_proto(const v1::Camera& m, const core::Camera& current) {
  core::Camera camera = current;
  camera.target = {m.target().x(), m.target().y(), m.target().z()};
  camera.orientation = glm::dquat(m.orientation().w(), m.orientation().x(), m.orientation().y(), m.orientation().z());
  camera.distance = m.distance();
  camera.fov_y_deg = m.fov_y_deg();
  camera.ortho_height_um = m.ortho_height_um();
  switch (m.projection()) {
    case v1::PROJECTION_ORTHOGRAPHIC: camera.projection = core::Projection::kOrthographic; break;
    case v1::PROJECTION_PERSPECTIVE: camera.projection = core::Projection::kPerspective; break;
    case v1::PROJECTION_UNSPECIFIED: break;
    default: return core::make_error(core::ErrorCode::kInvalidArgument, "camera projection is unknown");
  }
  if (auto status = core::validate(camera); !status) return status.error();
  // Re-normalize within the accepted tolerance so rounding in clients never accumulates.
  camera.orientation = glm::normalize(camera.orientation);
  return camera;
}

void camera_to_proto(const core::Camera& c, std::uint32_t view_id, v1::Camera* out) {
  out->set_view_id(view_id);
  auto* t = out->mutable_target();
  t->set_x(c.target.x);
  t->set_y(c.target.y);
  t->set_z(c.target.z);
  auto* q = out->mutable_orientation();
  q->set_w(c.orientation.w);
  q->set_x(c.orientation.x);
  q->set_y(c.orientation.y);
  q->set_z(c.orientation.z);
  out->set_distance(c.distance);
  out->set_fov_y_deg(c.fov_y_deg);
  out->set_ortho_height_um(c.ortho_height_um);
  out->set_projection(c.projection == core::Projection::kPerspective ? v1::PROJECTION_PERSPECTIVE
                                                                     : v1::PROJECTION_ORTHOGRAPHIC);
}

core::Result<core::ChannelParams> channel_params_from_proto(const v1::ChannelParams& m) {
  core::ChannelParams p;
  p.visible = m.visible();
  p.color = color_from_proto(m.color());
  p.invert = m.invert();
  p.low_threshold = m.low_threshold();
  p.high_threshold = m.high_threshold();
  p.soft_threshold = m.soft_threshold();
  p.boundary_low = m.boundary_low();
  p.boundary_high = m.boundary_high();
  p.boundary_max = m.boundary_max();
  p.offset_low = m.offset_low();
  p.offset_high = m.offset_high();
  p.gamma = m.gamma();
  p.alpha_power = m.alpha_power();
  p.luminance = m.luminance();
  p.alpha = m.alpha();
  p.shading = m.shading();
  p.shading_strength = m.shading_strength();
  p.shininess = m.shininess();
  if (m.has_tone()) p.tone = tone_from_proto(m.tone());
  if (auto status = core::validate(p); !status) return status.error();
  return p;
}

void channel_params_to_proto(const core::ChannelParams& p, v1::ChannelParams* out) {
  out->set_visible(p.visible);
  color_to_proto(p.color, out->mutable_color());
  out->set_invert(p.invert);
  out->set_low_threshold(p.low_threshold);
  out->set_high_threshold(p.high_threshold);
  out->set_soft_threshold(p.soft_threshold);
  out->set_boundary_low(p.boundary_low);
  out->set_boundary_high(p.boundary_high);
  out->set_boundary_max(p.boundary_max);
  out->set_offset_low(p.offset_low);
  out->set_offset_high(p.offset_high);
  out->set_gamma(p.gamma);
  out->set_alpha_power(p.alpha_power);
  out->set_luminance(p.luminance);
  out->set_alpha(p.alpha);
  out->set_shading(p.shading);
  out->set_shading_strength(p.shading_strength);
  out->set_shininess(p.shininess);
  tone_to_proto(p.tone, out->mutable_tone());
}

core::Result<core::ViewParams> view_params_from_proto(const v1::ViewParams& m, const core::ViewParams& current) {
  core::ViewParams v = current;
  switch (m.mode()) {
    case v1::RENDER_MODE_DVR: v.mode = core::RenderMode::kDvr; break;
    case v1::RENDER_MODE_MIP: v.mode = core::RenderMode::kMip; break;
    case v1::RENDER_MODE_UNSPECIFIED: break;
    default: return core::make_error(core::ErrorCode::kInvalidArgument, "view mode is unknown");
  }
  v.sample_distance_voxels = m.sample_distance_voxels();
  v.background = color_from_proto(m.background());
  v.depth_cue = m.depth_cue();
  auto camera = camera_from_proto(m.camera(), current.camera);
  if (!camera) return camera.error();
  v.camera = *camera;
  switch (m.channel_mix()) {
    case v1::CHANNEL_MIX_UNSPECIFIED: break;
    case v1::CHANNEL_MIX_DEPTH: v.channel_mix = core::ChannelMix::kDepth; break;
    case v1::CHANNEL_MIX_COMPOSITE: v.channel_mix = core::ChannelMix::kComposite; break;
    case v1::CHANNEL_MIX_LAYERED: v.channel_mix = core::ChannelMix::kLayered; break;
    default: return core::make_error(core::ErrorCode::kInvalidArgument, "view channel_mix is unknown");
  }
  if (m.colormap() != v1::COLORMAP_UNSPECIFIED) {
    if (m.colormap() < v1::COLORMAP_NONE || m.colormap() > v1::COLORMAP_MONOCHROME) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "view colormap is unknown");
    }
    v.colormap = static_cast<core::Colormap>(m.colormap() - v1::COLORMAP_NONE);
  }
  if (m.has_tone()) v.tone = tone_from_proto(m.tone());
  if (m.has_overlays()) {
    v.shading_overlay = m.overlays().shading();
    v.shadow_overlay = m.overlays().shadow();
    v.shadow_direction_deg = m.overlays().shadow_direction_deg();
  }
  if (m.has_clip()) {
    const auto& c = m.clip();
    v.clip.low = glm::vec3(c.low().x(), c.low().y(), c.low().z());
    v.clip.high = glm::vec3(c.high().x(), c.high().y(), c.high().z());
    // An absent rotation means "axis aligned", not a zero quaternion.
    v.clip.rotation = c.has_rotation() ? glm::dquat(c.rotation().w(), c.rotation().x(), c.rotation().y(), c.rotation().z())
                                       : glm::dquat(1, 0, 0, 0);
  }
  if (auto status = core::validate(v); !status) return status.error();
  return v;
}

void view_params_to_proto(const core::ViewParams& v, std::uint32_t view_id, v1::ViewParams* out) {
  out->set_view_id(view_id);
  out->set_mode(v.mode == core::RenderMode::kMip ? v1::RENDER_MODE_MIP : v1::RENDER_MODE_DVR);
  out->set_sample_distance_voxels(v.sample_distance_voxels);
  color_to_proto(v.background, out->mutable_background());
  out->set_depth_cue(v.depth_cue);
  camera_to_proto(v.camera, view_id, out->mutable_camera());
  out->set_channel_mix(v.channel_mix == core::ChannelMix::kComposite ? v1::CHANNEL_MIX_COMPOSITE
                       : v.channel_mix == core::ChannelMix::kLayered ? v1::CHANNEL_MIX_LAYERED
                                                                     : v1::CHANNEL_MIX_DEPTH);
  out->set_colormap(static_cast<v1::Colormap>(static_cast<int>(v.colormap) + v1::COLORMAP_NONE));
  tone_to_proto(v.tone, out->mutable_tone());
  auto* overlays = out->mutable_overlays();
  overlays->set_shading(v.shading_overlay);
  overlays->set_shadow(v.shadow_overlay);
  overlays->set_shadow_direction_deg(v.shadow_direction_deg);
  auto* clip = out->mutable_clip();
  clip->mutable_low()->set_x(v.clip.low.x);
  clip->mutable_low()->set_y(v.clip.low.y);
  clip->mutable_low()->set_z(v.clip.low.z);
  clip->mutable_high()->set_x(v.clip.high.x);
  clip->mutable_high()->set_y(v.clip.high.y);
  clip->mutable_high()->set_z(v.clip.high.z);
  clip->mutable_rotation()->set_w(v.clip.rotation.w);
  clip->mutable_rotation()->set_x(v.clip.rotation.x);
  clip->mutable_rotation()->set_y(v.clip.rotation.y);
  clip->mutable_rotation()->set_z(v.clip.rotation.z);
}

void scene_to_proto(const core::Scene& scene, const std::string& dataset_name, v1::Scene* out) {
  out->set_revision(scene.revision);
  out->set_dataset(dataset_name);
  out->set_timepoint(static_cast<std::uint32_t>(scene.timepoint));
  out->clear_channels();
  for (const auto& channel : scene.channels) channel_params_to_proto(channel, out->add_channels());
  view_params_to_proto(scene.view, 0, out->mutable_view());
  groups_to_proto(scene.groups, out->mutable_groups());
  playback_to_proto(scene.playback, out->mutable_playback());
  out->set_layout(static_cast<v1::ViewLayout>(static_cast<int>(scene.layout) + v1::VIEW_LAYOUT_SINGLE));
  out->set_camera_sync(scene.camera_sync);
  out->clear_extra_views();
  for (std::size_t v = 0; v < scene.extra_views.size(); ++v) {
    view_params_to_proto(scene.extra_views[v], static_cast<std::uint32_t>(v + 1), out->add_extra_views());
  }
}

core::Result<core::Scene> scene_from_proto(const v1::Scene& m, int channel_count) {
  if (m.channels_size() != channel_count) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            "scene has " + std::to_string(m.channels_size()) + " channels, dataset has " +
                                std::to_string(channel_count));
  }
  core::Scene scene;
  scene.revision = m.revision();
  scene.timepoint = static_cast<int>(m.timepoint());
  for (const auto& channel : m.channels()) {
    auto params = channel_params_from_proto(channel);
    if (!params) return params.error();
    scene.channels.push_back(*params);
  }
  auto view = view_params_from_proto(m.view(), core::ViewParams{});
  if (!view) return view.error();
  scene.view = *view;
  auto groups = groups_from_proto(m.groups(), channel_count);
  if (!groups) return groups.error();
  scene.groups = std::move(*groups);
  if (m.has_playback()) {
    auto playback = playback_from_proto(m.playback(), core::PlaybackParams{});
    if (!playback) return playback.error();
    scene.playback = *playback;
  }
  if (m.layout() != v1::VIEW_LAYOUT_UNSPECIFIED) {
    if (m.layout() < v1::VIEW_LAYOUT_SINGLE || m.layout() > v1::VIEW_LAYOUT_QUAD) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "view layout is unknown");
    }
    scene.layout = static_cast<core::ViewLayout>(m.layout() - v1::VIEW_LAYOUT_SINGLE);
  }
  scene.camera_sync = m.camera_sync();
  if (m.extra_views_size() > 3) return core::make_error(core::ErrorCode::kInvalidArgument, "at most 4 views");
  for (const auto& extra : m.extra_views()) {
    auto v = view_params_from_proto(extra, core::ViewParams{});
    if (!v) return v.error();
    scene.extra_views.push_back(*v);
  }
  if (auto status = core::validate_views(scene); !status) return status.error();
  return scene;
}

core::Result<core::PlaybackParams> playback_from_proto(const v1::Playback& m, const core::PlaybackParams& current) {
  core::PlaybackParams playback;
  playback.playing = m.playing();
  playback.loop = m.loop();
  playback.fps = m.fps() == 0.0f ? current.fps : m.fps();
  if (auto s = core::validate(playback); !s) return s.error();
  return playback;
}

void playback_to_proto(const core::PlaybackParams& playback, v1::Playback* out) {
  out->set_playing(playback.playing);
  out->set_fps(playback.fps);
  out->set_loop(playback.loop);
}

void dataset_info_to_proto(const core::DatasetInfo& info, v1::DatasetInfo* out) {
  out->set_name(info.name);
  out->set_format(info.format);
  out->set_size_x(static_cast<std::uint32_t>(info.dims.x));
  out->set_size_y(static_cast<std::uint32_t>(info.dims.y));
  out->set_size_z(static_cast<std::uint32_t>(info.dims.z));
  out->set_channel_count(static_cast<std::uint32_t>(info.channel_count));
  out->set_timepoint_count(static_cast<std::uint32_t>(info.timepoint_count));
  out->set_dtype(core::data_type_name(info.type));
  out->set_significant_bits(static_cast<std::uint32_t>(info.significant_bits));
  auto* voxel = out->mutable_voxel_size_um();
  voxel->set_x(info.voxel_size_um.x);
  voxel->set_y(info.voxel_size_um.y);
  voxel->set_z(info.voxel_size_um.z);
  out->set_voxel_size_from_file(info.voxel_size_from_file);
  for (const auto& channel : info.channels) {
    auto* c = out->add_channels();
    c->set_name(channel.name);
    c->set_excitation_nm(channel.excitation_nm.value_or(0.0));
    c->set_emission_nm(channel.emission_nm.value_or(0.0));
    color_to_proto(channel.color, c->mutable_color());
  }
}

}  // namespace fluocast::session
