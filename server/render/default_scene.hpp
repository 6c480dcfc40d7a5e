#pragma once
// The scene a dataset opens with: every channel visible in its SPEC §1 colour with the SPEC §2
// defaults, DVR, and an orthographic camera framing the whole box from the top. Used by the batch
// commands, benchmarks and tests; sessions start from it too.
#include "core/dataset.hpp"
#include "core/scene.hpp"

namespace fluocast::render {

core::Scene make_default_scene(const core::DatasetInfo& info, double aspect,
                               core::StandardView view = core::StandardView::kTop,
                               core::Projection projection = core::Projection::kOrthographic);

// The dataset box in µm (dims × voxel size), centred at the origin in world space.
glm::dvec3 dataset_extent_um(const core::DatasetInfo& info);

}  // namespace fluocast::render
