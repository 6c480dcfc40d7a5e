#pragma once
// Labels on bricked volumes (issue #9 point 5, SPEC §7): the host IDs of the labelled channel are
// drawn in bricks of that channel's layout (render/brick_layout.hpp), uploaded as R32UI through
// the brick cache and sampled nearest like the whole-volume LABELS variant. Plain data here.
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "gpu/gl.hpp"
#include "render/brick_layout.hpp"
#include "render/host_label_ids.hpp"

namespace fluocast::render {

// The labels of one frame's labelled channel (FrameSetup::label_block) for the bricked path.
struct BrickLabels {
  std::shared_ptr<const HostLabelIds> ids;  // the channel's dims (dense or sparse); null = none
  GLuint colors = 0;  // GL_TEXTURE_BUFFER of RGBA8 colours indexed by ID (label::LabelTextures)
};

// Per brick of `layout`: 1 when some voxel of its texture box (core + apron) holds a label (ID
// != 0), else 0. Bricks without a label are neither uploaded nor sampled: every sample there reads
// ID 0, which the label channel draws as nothing. IDs of other dims than layout.dims: none.
std::vector<std::uint8_t> label_brick_occupancy(const HostLabelIds& ids, const BrickLayout& layout);

}  // namespace fluocast::render
