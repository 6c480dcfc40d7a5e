#include "session/wire_format.hpp"

#include <cassert>

namespace fluocast::session {

namespace {

// Protobuf wire-format tags: (field_number << 3) | wire_type.
constexpr std::uint8_t kServerMessageFrameTag = (2 << 3) | 2;  // ServerMessage.frame, length-delimited
constexpr std::uint8_t kFrameJpegTag = (3 << 3) | 2;           // Frame.jpeg, length-delimited
constexpr std::uint8_t kFrameInputSeqTag = (10 << 3) | 0;      // Frame.input_seq, varint

std::size_t varint_size(std::uint64_t value) {
  std::size_t size = 1;
  while (value >= 0x80) {
    value >>= 7;
    ++size;
  }
  return size;
}

template <typename Out>
void put_varint(Out&& out, std::uint64_t value) {
  while (value >= 0x80) {
    out(static_cast<std::uint8_t>(value | 0x80));
    value >>= 7;
  }
  out(static_cast<std::uint8_t>(value));
}

}  // namespace

OutboundMessage control_message(const fluocast::v1::ServerMessage& message) {
  OutboundMessage out;
  out.kind = OutboundMessage::Kind::kControl;
  auto bytes = std::make_shared<std::string>();
  message.SerializeToString(bytes.get());
  out.parts[0] = std::move(bytes);
  return out;
}

OutboundMessage error_message(const core::Error& error, std::uint64_t request_seq) {
  fluocast::v1::ServerMessage message;
  auto* e = message.mutable_error();
  e->set_code(core::error_code_name(error.code));
  e->set_message(error.message);
  e->set_request_seq(request_seq);
  return control_message(message);
}

FrameParts make_frame_parts(const FrameMeta& meta, std::shared_ptr<const std::string> jpeg) {
  fluocast::v1::Frame frame;
  frame.set_view_id(meta.view_id);
  frame.set_seq(meta.seq);
  frame.set_scene_revision(meta.scene_revision);
  frame.set_tier(meta.tier);
  frame.set_width(meta.width);
  frame.set_height(meta.height);
  frame.set_render_ms(meta.render_ms);
  frame.set_encode_ms(meta.encode_ms);
  frame.set_jpeg_quality(meta.jpeg_quality);
  frame.set_timepoint(meta.timepoint);
  frame.set_resolution_level(meta.resolution_level);
  frame.set_codec(meta.png ? fluocast::v1::FRAME_CODEC_PNG : fluocast::v1::FRAME_CODEC_JPEG);
  auto fields = std::make_shared<std::string>();
  frame.SerializeToString(fields.get());
  const std::size_t jpeg_size = jpeg ? jpeg->size() : 0;
  fields->push_back(static_cast<char>(kFrameJpegTag));
  put_varint([&](std::uint8_t b) { fields->push_back(static_cast<char>(b)); }, jpeg_size);
  FrameParts parts;
  parts.meta = meta;
  parts.fields = std::move(fields);
  parts.jpeg = std::move(jpeg);
  return parts;
}

OutboundMessage frame_message(const FrameParts& frame, std::uint64_t input_seq) {
  OutboundMessage out;
  out.kind = OutboundMessage::Kind::kFrame;
  out.view_id = frame.meta.view_id;
  out.frame_seq = frame.meta.seq;
  const std::size_t jpeg_size = frame.jpeg ? frame.jpeg->size() : 0;
  const std::uint64_t frame_length = 1 + varint_size(input_seq) + frame.fields->size() + jpeg_size;
  std::size_t n = 0;
  auto put = [&](std::uint8_t b) {
    assert(n < out.head.size());
    out.head[n++] = b;
  };
  put(kServerMessageFrameTag);
  put_varint(put, frame_length);
  put(kFrameInputSeqTag);
  put_varint(put, input_seq);
  out.head_size = static_cast<std::uint8_t>(n);
  out.parts[0] = frame.fields;
  out.parts[1] = frame.jpeg;
  return out;
}

}  // namespace fluocast::session
