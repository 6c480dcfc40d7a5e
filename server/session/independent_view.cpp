#include "session/independent_view.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <boost/asio/post.hpp>

#include "session/frame_stages.hpp"
#include "session/strand_callbacks.hpp"

namespace fluocast::session {

namespace asio = boost::asio;
namespace v1 = fluocast::v1;

namespace {
constexpr auto kRetryDelay = std::chrono::milliseconds(10);
}  // namespace

std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::shared_ptr<IndependentView> IndependentView::create(Strand strand, Engines engines, Config config,
                                                         SceneSource scene, FrameSeqSource next_seq,
                                                         std::shared_ptr<ClientSink> sink, core::Camera camera,
                                                         std::pair<int, int> size) {
  return std::shared_ptr<IndependentView>(new IndependentView(std::move(strand), std::move(engines), std::move(config),
                                                              std::move(scene), std::move(next_seq), std::move(sink),
                                                              camera, size));
}

IndependentView::IndependentView(Strand strand, Engines engines, Config config, SceneSource scene,
                                 FrameSeqSource next_seq, std::shared_ptr<ClientSink> sink, core::Camera camera,
                                 std::pair<int, int> size)
    : strand_(std::move(strand)),
      engines_(std::move(engines)),
      config_(std::move(config)),
      scene_source_(std::move(scene)),
      next_seq_(std::move(next_seq)),
      sink_(std::move(sink)),
      camera_(camera),
      quality_(config_.quality),
      resolution_(config_.quality.min_scale),
      still_timer_(strand_),
      retry_timer_(strand_) {
  set_size(size.first, size.second);
}

void IndependentView::start() { request_render(); }

void IndependentView::set_size(int width, int height) {
  const double w = std::max(1, width);
  const double h = std::max(1, height);
  const double cap = config_.max_render_size;
  const double shrink = std::min({1.0, cap / w, cap / h});
  width_ = std::max(1, static_cast<int>(std::lround(w * shrink)));
  height_ = std::max(1, static_cast<int>(std::lround(h * shrink)));
}

void IndependentView::note_input(std::uint64_t seq, bool is_input) {
  version_++;
  if (seq != 0) {
    newest_input_seq_ = std::max(newest_input_seq_, seq);
    newest_input_received_ns_ = steady_now_ns();
  }
  if (is_input && quality_.tier_switching) {
    tier_ = stream::QualityTier::kInteractive;
    arm_still_timer();
  }
  request_render();
}

void IndependentView::set_camera(std::uint64_t seq, const core::Camera& camera) {
  if (closed_) return;
  camera_ = camera;
  note_input(seq, true);
}

void IndependentView::set_viewport(std::uint64_t seq, int width, int height) {
  if (closed_) return;
  const int old_width = width_;
  const int old_height = height_;
  set_size(width, height);
  if (width_ != old_width || height_ != old_height) note_input(seq, true);
}

void IndependentView::scene_changed(std::uint64_t seq, bool is_input) {
  if (closed_) return;
  note_input(seq, is_input);
}

void IndependentView::set_quality(const stream::QualitySettings& quality) {
  if (closed_) return;
  quality_ = quality;
  if (!quality_.tier_switching && tier_ == stream::QualityTier::kInteractive) {
    still_timer_.cancel();
    tier_ = stream::QualityTier::kStill;
  }
  // Render once with the new settings (e.g. a new still JPEG quality shows at once).
  version_++;
  dedup_.reset();
  request_render();
}

void IndependentView::close() {
  closed_ = true;
  still_timer_.cancel();
  retry_timer_.cancel();
  pending_encode_.reset();
  held_.reset();
  if (engines_.renderer != nullptr) engines_.renderer->forget(config_.render_key);
}

void IndependentView::arm_still_timer() {
  still_timer_.expires_after(quality_.still_delay);
  still_timer_.async_wait([weak = weak_from_this()](const boost::system::error_code& ec) {
    if (ec) return;
    auto self = weak.lock();
    if (!self || self->closed_ || self->tier_ == stream::QualityTier::kStill) return;
    self->tier_ = stream::QualityTier::kStill;
    self->version_++;
    self->request_render();
  });
}

void IndependentView::acknowledge(const v1::FrameAck& ack) {
  if (closed_ || ack.view_id() != config_.view_id) return;
  // Cumulative, like the shared view: every frame up to the acked seq has arrived.
  const std::int64_t now = steady_now_ns();
  int kept = 0;
  for (int i = 0; i < in_flight_count_; ++i) {
    if (in_flight_[i].seq > ack.seq()) {
      in_flight_[kept++] = in_flight_[i];
    } else if (in_flight_[i].input_received_ns != 0 && engines_.metrics) {
      engines_.metrics->input_to_frame_ms.observe(static_cast<double>(now - in_flight_[i].input_received_ns) / 1e6);
    }
  }
  in_flight_count_ = kept;
  if (held_ && in_flight_count_ < config_.max_unacked_frames) {
    FrameParts frame = std::move(*held_);
    held_.reset();
    send(frame, held_input_seq_, held_input_received_ns_);
  }
}

void IndependentView::request_render() {
  if (closed_ || render_in_flight_ || rendered_version_ == version_ || engines_.renderer == nullptr) return;
  render::RenderJob job;
  if (!scene_source_(job) || !job.timepoint) return;
  RenderMeta meta;
  meta.version = version_;
  meta.scene_revision = job.scene.revision;
  meta.timepoint = job.timepoint->index;
  meta.tier = tier_;
  meta.scale = tier_ == stream::QualityTier::kInteractive ? resolution_.scale() : 1.0;
  meta.input_seq = newest_input_seq_;
  if (newest_input_seq_ > reflected_input_seq_) meta.input_received_ns = newest_input_received_ns_;
  job.scene.view.camera = camera_;
  // Looking around independently is one view (view 0's settings) even in a multi-view layout.
  job.scene.layout = core::ViewLayout::kSingle;
  job.scene.extra_views.clear();
  // Interactive frames may draw a coarser pyramid level, as the shared view's do (issue #9 p2).
  if (meta.tier == stream::QualityTier::kInteractive) apply_interactive_tier(job, quality_.interactive_step_factor);
  job.width = std::max(1, static_cast<int>(std::lround(width_ * meta.scale)));
  job.height = std::max(1, static_cast<int>(std::lround(height_ * meta.scale)));
  job.on_done = on_strand_while_alive(
      weak_from_this(), strand_,
      [meta](IndependentView& self, core::Result<std::shared_ptr<const render::RenderedImage>> result) {
        self.on_rendered(meta, std::move(result));
      });
  render_in_flight_ = true;
  rendered_version_ = version_;
  engines_.renderer->submit(config_.render_key, std::move(job));
}

void IndependentView::on_rendered(RenderMeta meta,
                                  core::Result<std::shared_ptr<const render::RenderedImage>> result) {
  render_in_flight_ = false;
  if (closed_) return;
  if (!result) {
    // Queue full (kResourceExhausted) or a render failure: try the newest state again shortly;
    // the shared view reports GPU failures to everyone already.
    rendered_version_ = 0;
    retry_after(retry_timer_, kRetryDelay, weak_from_this(), [](IndependentView& self) { self.request_render(); });
    return;
  }
  pending_encode_ = PendingEncode{std::move(*result), meta};  // latest wins
  try_encode();
  request_render();
}

void IndependentView::try_encode() {
  if (closed_ || encode_in_flight_ || !pending_encode_ || engines_.encoders == nullptr) return;
  const PendingEncode& pending = *pending_encode_;
  stream::EncodeTask task = encode_task(
      pending.image, pending.meta.tier == stream::QualityTier::kInteractive ? quality_.interactive : quality_.still);
  task.on_done = on_strand_while_alive(weak_from_this(), strand_,
                                       [meta = pending.meta, image = pending.image](
                                           IndependentView& self, core::Result<stream::EncodedFrame> result) {
                                         self.on_encoded(meta, image, std::move(result));
                                       });
  if (!engines_.encoders->try_submit(std::move(task))) {
    retry_after(retry_timer_, kRetryDelay, weak_from_this(), [](IndependentView& self) { self.try_encode(); });
    return;
  }
  encode_in_flight_ = true;
  pending_encode_.reset();
}

void IndependentView::on_encoded(RenderMeta meta, std::shared_ptr<const render::RenderedImage> image,
                                 core::Result<stream::EncodedFrame> result) {
  encode_in_flight_ = false;
  if (closed_) return;
  if (result && meta.version > fanned_version_) {
    fanned_version_ = meta.version;
    const double frame_ms = image->render_ms + result->encode_ms;
    if (meta.tier == stream::QualityTier::kInteractive) resolution_.record(frame_ms, meta.scale, quality_.frame_budget_ms);
    observe_encoded_frame(engines_.metrics.get(), *image, *result);
    if (!dedup_.is_duplicate(result->jpeg)) {
      const std::uint64_t seq = next_seq_();
      if (seq != 0) {
        const FrameMeta frame = encoded_frame_meta(
            {config_.view_id, seq, meta.scene_revision, meta.tier, meta.timepoint}, *image, *result);
        reflected_input_seq_ = std::max(reflected_input_seq_, meta.input_seq);
        deliver(make_frame_parts(frame, result->jpeg), meta.input_seq, meta.input_received_ns);
      }
    }
  }
  try_encode();
}

void IndependentView::deliver(FrameParts frame, std::uint64_t input_seq, std::int64_t input_received_ns) {
  if (in_flight_count_ < config_.max_unacked_frames) {
    send(frame, input_seq, input_received_ns);
    return;
  }
  // Keep the oldest unreported input mark so a superseded frame's latency is still counted.
  if (!held_ || held_input_received_ns_ == 0) held_input_received_ns_ = input_received_ns;
  held_ = std::move(frame);
  held_input_seq_ = input_seq;
}

void IndependentView::send(const FrameParts& frame, std::uint64_t input_seq, std::int64_t input_received_ns) {
  if (in_flight_count_ < static_cast<int>(in_flight_.size())) {
    in_flight_[in_flight_count_++] = Sent{frame.meta.seq, input_received_ns};
  }
  held_input_received_ns_ = 0;
  frames_sent_++;
  sink_->send(frame_message(frame, input_seq));
}

}  // namespace fluocast::session
