#pragma once
// The stages every stream of frames goes through, the shared view's and each independent view's
// alike: the interactive tier of a render job, the encode task of a rendered image, the metrics of
// an encoded frame and its Frame header. One definition, so an independent view's frames say the
// same things (the pyramid level included) as the shared view's.
#include <cstdint>
#include <memory>

#include "render/render_thread.hpp"
#include "session/metrics.hpp"
#include "session/wire_format.hpp"
#include "stream/encoder_pool.hpp"
#include "stream/quality_controller.hpp"

namespace fluocast::session {

// While the view moves: fewer samples per ray in every view (capped at core::validate's bound)
// and permission to draw a coarser pyramid level; the still restores both.
void apply_interactive_tier(render::RenderJob& job, double step_factor);

// An encode of `image` (kept alive by the task) at `params`; the caller sets on_done.
stream::EncodeTask encode_task(const std::shared_ptr<const render::RenderedImage>& image,
                               const stream::EncodeParams& params);

// Records the frame's render and encode times and its size; `metrics` may be null.
void observe_encoded_frame(SessionMetrics* metrics, const render::RenderedImage& image,
                           const stream::EncodedFrame& encoded);

struct FrameOrigin {
  std::uint32_t view_id = 0;
  std::uint64_t seq = 0;
  std::uint64_t scene_revision = 0;
  stream::QualityTier tier = stream::QualityTier::kStill;
  int timepoint = 0;
};

// The Frame header of an encoded image: sizes, timings, quality, timepoint and pyramid level.
FrameMeta encoded_frame_meta(const FrameOrigin& origin, const render::RenderedImage& image,
                             const stream::EncodedFrame& encoded);

}  // namespace fluocast::session
