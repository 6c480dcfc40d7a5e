#include "session/frame_stages.hpp"

#include <algorithm>

namespace fluocast::session {
namespace {

constexpr float kMaxSampleDistance = 10.0f;  // core::validate's upper bound

float coarser(float sample_distance_voxels, double step_factor) {
  return std::min(kMaxSampleDistance, sample_distance_voxels * static_cast<float>(step_factor));
}

}  // namespace

void apply_interactive_tier(render::RenderJob& job, double step_factor) {
  job.scene.view.sample_distance_voxels = coarser(job.scene.view.sample_distance_voxels, step_factor);
  for (auto& view : job.scene.extra_views) view.sample_distance_voxels = coarser(view.sample_distance_voxels, step_factor);
  job.interactive = true;
}

stream::EncodeTask encode_task(const std::shared_ptr<const render::RenderedImage>& image,
                               const stream::EncodeParams& params) {
  stream::EncodeTask task;
  task.image = stream::ImageView{image->width, image->height, image->bottom_up, image->rgba};
  task.params = params;
  task.keepalive = image;
  return task;
}

void observe_encoded_frame(SessionMetrics* metrics, const render::RenderedImage& image,
                           const stream::EncodedFrame& encoded) {
  if (metrics == nullptr) return;
  metrics->render_ms.observe(image.render_ms);
  metrics->encode_ms.observe(encoded.encode_ms);
  metrics->frame_bytes.observe(static_cast<double>(encoded.jpeg->size()));
}

FrameMeta encoded_frame_meta(const FrameOrigin& origin, const render::RenderedImage& image,
                             const stream::EncodedFrame& encoded) {
  FrameMeta frame;
  frame.view_id = origin.view_id;
  frame.seq = origin.seq;
  frame.scene_revision = origin.scene_revision;
  frame.tier = origin.tier == stream::QualityTier::kInteractive ? fluocast::v1::QUALITY_TIER_INTERACTIVE
                                                                : fluocast::v1::QUALITY_TIER_STILL;
  frame.width = static_cast<std::uint32_t>(encoded.width);
  frame.height = static_cast<std::uint32_t>(encoded.height);
  frame.render_ms = static_cast<float>(image.render_ms);
  frame.encode_ms = static_cast<float>(encoded.encode_ms);
  frame.jpeg_quality = static_cast<std::uint32_t>(encoded.quality);
  frame.timepoint = static_cast<std::uint32_t>(origin.timepoint);
  frame.resolution_level = static_cast<std::uint32_t>(std::max(image.level, 0));
  frame.png = encoded.png;
  return frame;
}

}  // namespace fluocast::session
