#pragma once
// Protobuf envelopes as OutboundMessages. Control messages are serialized whole. A Frame is split:
// the fields shared by every client (sizes, timings, the JPEG) are serialized once per frame and the
// per-client field input_seq goes into the message head, so fan-out copies no pixels. Protobuf
// accepts fields in any order, so head + shared fields + JPEG parse as one ServerMessage{frame}.
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "core/result.hpp"
#include "fluocast/v1/fluocast.pb.h"
#include "session/outbound_message.hpp"

namespace fluocast::session {

OutboundMessage control_message(const fluocast::v1::ServerMessage& message);

// A client-visible error: a stable code and a short message (never an internal path).
OutboundMessage error_message(const core::Error& error, std::uint64_t request_seq);

struct FrameMeta {
  std::uint32_t view_id = 0;
  std::uint64_t seq = 0;
  std::uint64_t scene_revision = 0;
  fluocast::v1::QualityTier tier = fluocast::v1::QUALITY_TIER_STILL;
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  float render_ms = 0.0f;
  float encode_ms = 0.0f;
  std::uint32_t jpeg_quality = 0;
  std::uint32_t timepoint = 0;
  std::uint32_t resolution_level = 0;  // pyramid level shown (issue #9)
  bool png = false;  // the image bytes are a PNG (lossless still), not a JPEG
};

// One encoded frame, ready to be addressed to any number of clients.
struct FrameParts {
  FrameMeta meta;
  std::shared_ptr<const std::string> fields;  // serialized Frame fields + the JPEG field's tag/length
  std::shared_ptr<const std::string> jpeg;
};

FrameParts make_frame_parts(const FrameMeta& meta, std::shared_ptr<const std::string> jpeg);

// The frame as one client receives it: input_seq is the newest of its inputs the frame reflects.
OutboundMessage frame_message(const FrameParts& frame, std::uint64_t input_seq);

}  // namespace fluocast::session
