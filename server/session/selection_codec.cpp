#include "session/selection_codec.hpp"

#include <cmath>
#include <string>

#include <glm/gtc/quaternion.hpp>

#include "session/scene_codec.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;

namespace {

core::Error invalid(std::string message) {
  return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message));
}

core::Result<segment::BrushType> brush_type_from_proto(v1::BrushType type) {
  switch (type) {
    case v1::BRUSH_TYPE_SELECT: return segment::BrushType::kSelect;
    case v1::BRUSH_TYPE_APPEND: return segment::BrushType::kAppend;
    case v1::BRUSH_TYPE_ERASE: return segment::BrushType::kErase;
    case v1::BRUSH_TYPE_DIFFUSE: return segment::BrushType::kDiffuse;
    default: return invalid("brush type must be select, append, erase or diffuse");
  }
}

segment::BrushSettings settings_from_proto(const v1::BrushSettings& m) {
  segment::BrushSettings s;
  if (m.has_inner_radius_px()) s.inner_radius_px = m.inner_radius_px();
  if (m.has_outer_radius_px()) s.outer_radius_px = m.outer_radius_px();
  if (m.has_seed_threshold()) s.seed_threshold = m.seed_threshold();
  if (m.has_value_falloff()) s.value_falloff = m.value_falloff();
  if (m.has_edge_falloff()) s.edge_falloff = m.edge_falloff();
  if (m.has_edge_threshold()) s.edge_threshold = m.edge_threshold();
  if (m.has_three_sigma_cutoff()) s.three_sigma_cutoff = m.three_sigma_cutoff();
  // Larger than any valid count but still an int: validate() reports it instead of wrapping.
  if (m.has_iterations()) s.iterations = static_cast<int>(std::min<std::uint32_t>(m.iterations(), 1u << 30));
  if (m.has_scale_iterations_with_size()) s.scale_iterations_with_size = m.scale_iterations_with_size();
  if (m.has_pressure_scales_size()) s.pressure_scales_size = m.pressure_scales_size();
  return s;
}

}  // namespace

std::vector<segment::ClipPlane> clip_planes(const core::ClipParams& clip, glm::ivec3 dims, glm::dvec3 voxel_size_um) {
  std::vector<segment::ClipPlane> planes;
  const glm::dvec3 extent = glm::dvec3(dims) * voxel_size_um;
  const glm::dquat rotation = glm::normalize(glm::dquat(clip.rotation));
  const bool rotated = rotation != glm::dquat(1.0, 0.0, 0.0, 0.0);
  // The renderer keeps p with lo <= R⁻¹p <= hi per axis (R = the plane set's rotation), i.e.
  // lo_a <= (R e_a)·p <= hi_a.
  for (int a = 0; a < 3; ++a) {
    glm::dvec3 e(0.0);
    e[a] = 1.0;
    const glm::dvec3 axis = rotation * e;
    const double lo = -0.5 * extent[a] + static_cast<double>(clip.low[a]) * extent[a];
    const double hi = -0.5 * extent[a] + static_cast<double>(clip.high[a]) * extent[a];
    if (rotated || clip.low[a] > 0.0f) planes.push_back({axis, -lo});
    if (rotated || clip.high[a] < 1.0f) planes.push_back({-axis, hi});
  }
  return planes;
}

core::Result<segment::StrokeRequest> stroke_from_proto(const v1::Brush& brush, const StrokeContext& context) {
  segment::StrokeRequest request;
  auto type = brush_type_from_proto(brush.type());
  if (!type) return type.error();
  request.type = *type;
  request.brush = settings_from_proto(brush.settings());
  if (brush.points_size() == 0) return invalid("stroke has no points");
  if (static_cast<std::size_t>(brush.points_size()) > segment::kMaxStrokePoints) {
    return invalid("stroke has more than " + std::to_string(segment::kMaxStrokePoints) + " points");
  }
  request.points.reserve(static_cast<std::size_t>(brush.points_size()));
  for (const auto& p : brush.points()) {
    request.points.push_back({glm::dvec2(p.x(), p.y()), static_cast<double>(p.pressure())});
  }
  if (brush.has_viewport() && (brush.viewport().width() != 0 || brush.viewport().height() != 0)) {
    const auto w = brush.viewport().width();
    const auto h = brush.viewport().height();
    const auto max = static_cast<std::uint32_t>(segment::kMaxViewportSide);
    if (w == 0 || h == 0 || w > max || h > max) {
      return invalid("stroke viewport must be 1.." + std::to_string(max) + " pixels per side");
    }
    request.viewport = {static_cast<int>(w), static_cast<int>(h)};
  } else {
    request.viewport = {context.viewport_width, context.viewport_height};
  }
  const core::Camera& current = context.scene->view.camera;
  if (brush.has_camera()) {
    auto camera = camera_from_proto(brush.camera(), current);
    if (!camera) return camera.error();
    request.camera = *camera;
  } else {
    request.camera = current;
  }
  request.clip_planes = clip_planes(context.scene->view.clip, context.dims, context.voxel_size_um);
  if (auto s = segment::validate(request); !s) return s.error();
  return request;
}

core::Result<segment::ChannelOp> channel_op_from_proto(v1::ChannelOp op) {
  switch (op) {
    case v1::CHANNEL_OP_ADD: return segment::ChannelOp::kAdd;
    case v1::CHANNEL_OP_SUBTRACT: return segment::ChannelOp::kSubtract;
    case v1::CHANNEL_OP_DIVIDE: return segment::ChannelOp::kDivide;
    case v1::CHANNEL_OP_MIN: return segment::ChannelOp::kMin;
    case v1::CHANNEL_OP_INVERT: return segment::ChannelOp::kInvert;
    default: return invalid("channel operation must be add, subtract, divide, min or invert");
  }
}

void selection_state_to_proto(const SelectionSummary& s, v1::SelectionState* out) {
  out->set_channel_index(s.channel_index);
  out->set_stroke_id(s.stroke_id);
  out->set_selected_voxels(s.stats.selected_voxels);
  out->set_selected_volume_um3(s.stats.selected_volume_um3);
  out->set_mean_intensity(s.stats.mean_intensity);
  if (!s.stats.empty()) {
    auto* lo = out->mutable_bbox_lo();
    lo->set_x(s.stats.bbox_lo.x);
    lo->set_y(s.stats.bbox_lo.y);
    lo->set_z(s.stats.bbox_lo.z);
    auto* hi = out->mutable_bbox_hi();
    hi->set_x(s.stats.bbox_hi.x);
    hi->set_y(s.stats.bbox_hi.y);
    hi->set_z(s.stats.bbox_hi.z);
  }
  out->set_iterations(static_cast<std::uint32_t>(s.iterations));
  out->set_converged(s.converged);
  out->set_undo_steps(static_cast<std::uint32_t>(s.undo_steps));
  out->set_redo_steps(static_cast<std::uint32_t>(s.redo_steps));
}

}  // namespace fluocast::session
