#pragma once
// CPU twin of segment/weight_map.hpp (SPEC §6 tone-mapping weight map), written independently of
// server/segment/: the painted channel alone rendered by the double-precision reference ray
// caster from the stroke's camera, once with the scene's 2D tones and once without, and per pixel
// max(r,g,b) of the toned view image over that of the untoned one (1 where the untoned pixel is
// darker than 1/1024, clamped to [0, 64]); row 0 at the top.
#include "core/camera.hpp"
#include "core/dataset.hpp"
#include "core/scene.hpp"
#include "segment/brush.hpp"

namespace fluocast::reference {

segment::WeightMap reference_weight_map(const core::Timepoint& timepoint, const core::Scene& displayed, int channel,
                                        const core::Camera& camera, segment::Viewport viewport);

}  // namespace fluocast::reference
