#pragma once
// Protocol <-> segment translation for paint selection (issue #6): Brush -> segment::StrokeRequest,
// statistics -> SelectionState, ChannelCalculation -> segment::ChannelOp. Validation is complete
// here (segment::validate included), so a bad message is an Error before anything runs.
#include <cstdint>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/scene.hpp"
#include "fluocast/v1/fluocast.pb.h"
#include "segment/brush.hpp"
#include "segment/channel_calc.hpp"
#include "segment/mask_stats.hpp"

namespace fluocast::session {

struct StrokeContext {
  const core::Scene* scene = nullptr;   // the current scene: camera fallback and clip planes
  glm::ivec3 dims{0};                   // the dataset's voxel grid
  glm::dvec3 voxel_size_um{1.0};
  int viewport_width = 0;               // the session's render size (fallback viewport)
  int viewport_height = 0;
};

// The stroke as the engine takes it: the camera it was drawn under (or the scene's), its viewport
// (or the session's), the scene's clip box as planes. kInvalidArgument for any bad value.
core::Result<segment::StrokeRequest> stroke_from_proto(const fluocast::v1::Brush& brush, const StrokeContext& context);

// SPEC §5's clip box of `clip` as up to six half spaces in world µm (only planes that can cut).
std::vector<segment::ClipPlane> clip_planes(const core::ClipParams& clip, glm::ivec3 dims, glm::dvec3 voxel_size_um);

core::Result<segment::ChannelOp> channel_op_from_proto(fluocast::v1::ChannelOp op);

struct SelectionSummary {
  std::uint32_t channel_index = 0;
  std::uint64_t stroke_id = 0;
  segment::MaskStats stats;
  int iterations = 0;
  bool converged = false;
  std::size_t undo_steps = 0;
  std::size_t redo_steps = 0;
};
void selection_state_to_proto(const SelectionSummary& summary, fluocast::v1::SelectionState* out);

}  // namespace fluocast::session
