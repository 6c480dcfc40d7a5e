#pragma once
// The private view of one client that looks around on its own (SetFollow{independent}): its own
// camera, render size, quality settings and render key, and frames addressed only to that client.
// Everything else in the picture (channels, view parameters, timepoint) comes from the shared
// scene through `SceneSource`, so the session's other parameters still apply.
//
// Same rules as the shared frame loop (session.hpp): one render and one encode in flight, newest
// state wins; interactive tier while this client moves its camera, still tier after the idle
// delay; at most `max_unacked_frames` frames in flight to the client, beyond that only the newest
// waits for an ack; identical bytes are not re-sent.
//
// Threading: every method runs on the owning session's strand; render and encode results are
// posted back to it. close() makes every later callback a no-op.
#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>

#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>

#include "core/result.hpp"
#include "core/scene.hpp"
#include "fluocast/v1/fluocast.pb.h"
#include "render/render_thread.hpp"
#include "session/metrics.hpp"
#include "session/outbound_message.hpp"
#include "session/wire_format.hpp"
#include "stream/encoder_pool.hpp"
#include "stream/frame_deduplicator.hpp"
#include "stream/quality_controller.hpp"

namespace fluocast::session {

class IndependentView : public std::enable_shared_from_this<IndependentView> {
 public:
  using Strand = boost::asio::strand<boost::asio::any_io_executor>;
  // Fills `job.timepoint` and `job.scene` from the shared scene; false when there is nothing to
  // draw (the session closed).
  using SceneSource = std::function<bool(render::RenderJob& job)>;
  // The next frame sequence number of the session (one counter, so a client's acks stay
  // cumulative when it switches between the shared and its own view); 0 = the session is gone.
  using FrameSeqSource = std::function<std::uint64_t()>;

  struct Config {
    std::uint64_t render_key = 0;
    std::uint32_t view_id = 0;
    int max_unacked_frames = 2;
    int max_render_size = 4096;
    stream::QualitySettings quality;
  };
  struct Engines {
    render::RenderThread* renderer = nullptr;
    stream::EncoderPool* encoders = nullptr;
    std::shared_ptr<SessionMetrics> metrics;  // optional
  };

  static std::shared_ptr<IndependentView> create(Strand strand, Engines engines, Config config, SceneSource scene,
                                                 FrameSeqSource next_seq, std::shared_ptr<ClientSink> sink,
                                                 core::Camera camera, std::pair<int, int> size);
  IndependentView(const IndependentView&) = delete;
  IndependentView& operator=(const IndependentView&) = delete;

  const core::Camera& camera() const { return camera_; }
  const stream::QualitySettings& quality() const { return quality_; }
  std::uint64_t frames_sent() const { return frames_sent_; }

  // Renders the first frame (the still of the camera the client started from).
  void start();
  // The client's own camera moved: interactive tier until it rests.
  void set_camera(std::uint64_t seq, const core::Camera& camera);
  void set_viewport(std::uint64_t seq, int width, int height);
  // The shared scene's other parameters changed (seq: the input of this client that did it, 0 if
  // another client did); `is_input`: an interaction (interactive tier) rather than a one-off.
  void scene_changed(std::uint64_t seq, bool is_input);
  void set_quality(const stream::QualitySettings& quality);
  void acknowledge(const fluocast::v1::FrameAck& ack);
  void close();

 private:
  struct RenderMeta {
    std::uint64_t version = 0;
    std::uint64_t scene_revision = 0;
    stream::QualityTier tier = stream::QualityTier::kStill;
    double scale = 1.0;
    std::uint64_t input_seq = 0;       // newest input of the client this render reflects
    std::int64_t input_received_ns = 0;  // its arrival (steady clock), 0 if not new
    int timepoint = 0;                   // the dataset timepoint drawn
  };
  struct PendingEncode {
    std::shared_ptr<const render::RenderedImage> image;
    RenderMeta meta;
  };
  struct Sent {
    std::uint64_t seq = 0;
    std::int64_t input_received_ns = 0;
  };

  IndependentView(Strand strand, Engines engines, Config config, SceneSource scene, FrameSeqSource next_seq,
                  std::shared_ptr<ClientSink> sink, core::Camera camera, std::pair<int, int> size);
  void note_input(std::uint64_t seq, bool is_input);
  void set_size(int width, int height);
  void arm_still_timer();
  void request_render();
  void on_rendered(RenderMeta meta, core::Result<std::shared_ptr<const render::RenderedImage>> result);
  void try_encode();
  void on_encoded(RenderMeta meta, std::shared_ptr<const render::RenderedImage> image,
                  core::Result<stream::EncodedFrame> result);
  void deliver(FrameParts frame, std::uint64_t input_seq, std::int64_t input_received_ns);
  void send(const FrameParts& frame, std::uint64_t input_seq, std::int64_t input_received_ns);

  Strand strand_;
  const Engines engines_;
  const Config config_;
  const SceneSource scene_source_;
  const FrameSeqSource next_seq_;
  const std::shared_ptr<ClientSink> sink_;

  core::Camera camera_;
  stream::QualitySettings quality_;
  stream::ResolutionController resolution_;
  stream::QualityTier tier_ = stream::QualityTier::kStill;
  int width_ = 1;
  int height_ = 1;
  std::uint64_t version_ = 1;
  std::uint64_t rendered_version_ = 0;
  std::uint64_t fanned_version_ = 0;
  std::uint64_t newest_input_seq_ = 0;
  std::int64_t newest_input_received_ns_ = 0;
  std::uint64_t reflected_input_seq_ = 0;
  bool render_in_flight_ = false;
  bool encode_in_flight_ = false;
  std::optional<PendingEncode> pending_encode_;
  std::array<Sent, 8> in_flight_{};
  int in_flight_count_ = 0;
  std::optional<FrameParts> held_;  // newest frame waiting for an ack (latest wins)
  std::uint64_t held_input_seq_ = 0;
  std::int64_t held_input_received_ns_ = 0;
  stream::FrameDeduplicator dedup_;
  boost::asio::steady_timer still_timer_;
  boost::asio::steady_timer retry_timer_;
  std::uint64_t frames_sent_ = 0;
  bool closed_ = false;
};

// Steady-clock nanoseconds (input arrival marks for the input-to-frame histogram).
std::int64_t steady_now_ns();

}  // namespace fluocast::session
