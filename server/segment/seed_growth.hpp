#pragma once
// Headless entry of `fluocast segment` (app/ parses the command line and writes the TIFF): grows a
// selection from 3D seed points with the same GPU engine as the paint brush.
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/scene.hpp"
#include "core/volume.hpp"
#include "gpu/shader_library.hpp"
#include "segment/brush_engine.hpp"

namespace fluocast::segment {

// "x,y,z" voxel coordinates (integers ≥ 0) → a seed; anything else → kInvalidArgument.
core::Result<glm::ivec3> parse_seed(std::string_view text);

struct SeedGrowthOutcome {
  core::Volume mask;  // u8: 255 selected, 0 elsewhere; the channel's dims and voxel size
  StrokeResult result;
};

// Runs on the calling thread, which must have a current GL 4.5 context (app/ creates a
// gpu::EglContext). `channel` must have its range computed (intensity scale, SPEC §1).
core::Result<SeedGrowthOutcome> grow_selection_from_seeds(const core::Volume& channel, const core::ChannelParams& tf,
                                                          const SeedGrowthRequest& request,
                                                          gpu::ShaderLibrary& shaders);

}  // namespace fluocast::segment
