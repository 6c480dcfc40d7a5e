#pragma once
// What a session hands to a client's transport. A message is a small per-client head followed by
// up to two shared byte blocks, written as one WebSocket message (scatter/gather): a frame's JPEG
// is encoded once and fanned out to every client without copies, while the per-client fields
// (input_seq) live in the head. No protobuf or Beast types appear here.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace fluocast::session {

struct OutboundMessage {
  enum class Kind : std::uint8_t {
    kControl,  // never dropped, delivered in order (or the connection is closed)
    kFrame,    // may be replaced by a newer frame of the same view while still queued
  };
  Kind kind = Kind::kControl;
  std::uint32_t view_id = 0;
  std::uint64_t frame_seq = 0;
  std::array<std::uint8_t, 32> head{};
  std::uint8_t head_size = 0;
  std::array<std::shared_ptr<const std::string>, 2> parts;

  std::size_t size() const {
    std::size_t total = head_size;
    for (const auto& part : parts) total += part ? part->size() : 0;
    return total;
  }
};

// The transport side of one client (net's WebSocket connection implements it).
class ClientSink {
 public:
  virtual ~ClientSink() = default;
  // Thread-safe and non-blocking. Control messages keep their order; if a client falls so far
  // behind that its control backlog exceeds the transport's bound, the transport closes it.
  virtual void send(OutboundMessage message) = 0;
  // Closes the connection (e.g. after a fatal protocol violation). Thread-safe.
  virtual void close() = 0;
};

}  // namespace fluocast::session
