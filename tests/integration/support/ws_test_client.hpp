#pragma once
// Test-side clients of a running fluocast server, with Beast kept out of this header so each
// test file compiles quickly: a WebSocket client speaking the protobuf protocol (messages are
// read by a background async read into a queue; receive() waits with a timeout) and a raw HTTP
// GET that sends the target byte for byte (traversal tests need exactly that).
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/result.hpp"
#include "fluocast/v1/fluocast.pb.h"

namespace fluocast::test {

class WsTestClient {
 public:
  // Connects and completes the WebSocket handshake; `origin` empty sends no Origin header.
  static core::Result<std::unique_ptr<WsTestClient>> connect(const std::string& host, std::uint16_t port,
                                                             const std::string& origin = "",
                                                             const std::string& target = "/ws");
  ~WsTestClient();
  WsTestClient(const WsTestClient&) = delete;
  WsTestClient& operator=(const WsTestClient&) = delete;

  bool send(const fluocast::v1::ClientMessage& message);
  bool send_bytes(const std::string& bytes, bool binary = true);
  // The next message, or nothing after `timeout` (the connection stays usable).
  std::optional<fluocast::v1::ServerMessage> receive(std::chrono::milliseconds timeout);
  // Receives until `match` accepts a message and returns it; other messages are handed to
  // `skipped` (when given) and otherwise dropped.
  std::optional<fluocast::v1::ServerMessage> receive_until(
      const std::function<bool(const fluocast::v1::ServerMessage&)>& match, std::chrono::milliseconds timeout,
      const std::function<void(const fluocast::v1::ServerMessage&)>& skipped = {});
  bool is_open() const;
  std::size_t bytes_received() const;
  // Shrinks the kernel's receive buffer (SO_RCVBUF), so a client that stops reading fills its
  // socket after a few frames and the server's writes to it stall.
  void shrink_receive_buffer(int bytes);

  struct Impl;

 private:
  explicit WsTestClient(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct HttpResult {
  int status = 0;
  std::string content_type;
  std::string body;
};

// GET `raw_target` with optional extra header lines ("Name: value").
core::Result<HttpResult> http_get(const std::string& host, std::uint16_t port, const std::string& raw_target,
                                  const std::vector<std::string>& headers = {});

// A client that has said Hello and got its Welcome.
struct JoinRequest {
  std::string session_id;  // empty: a new session
  std::string token;
  int width = 48;  // viewport
  int height = 48;
  std::string client_name;
};
struct JoinedClient {
  std::unique_ptr<WsTestClient> client;
  fluocast::v1::Welcome welcome;
};
// Connects to 127.0.0.1:`port`, sends Hello (seq 1) and waits up to 30 s for the Welcome; the
// error says what came instead (an Error's code and message, or nothing).
core::Result<JoinedClient> join_session(std::uint16_t port, const JoinRequest& request);

// FrameAck for `frame`, sent as client message `seq`.
fluocast::v1::ClientMessage make_frame_ack(std::uint64_t seq, const fluocast::v1::Frame& frame);
// Camera message: `start` turned by `yaw` radians about its own up axis.
fluocast::v1::ClientMessage make_turned_camera(std::uint64_t seq, const fluocast::v1::Camera& start, double yaw);

// A brush stroke straight across the middle row of a square view (y 0.5, x from x0 to x1 in
// `points` evenly spaced points, pressure 0.5) with the settings the integration tests share.
struct StrokeSpec {
  std::uint64_t seq = 0;
  std::uint64_t stroke_id = 0;
  fluocast::v1::BrushType type = fluocast::v1::BRUSH_TYPE_SELECT;
  double x0 = 0.2;
  double x1 = 0.8;
  int points = 9;
  double inner_radius_px = 6;
  double outer_radius_px = 16;
  int view = 64;  // the viewport's width and height the stroke was drawn in
};
// `camera`: the camera the stroke was drawn under; channel 0.
fluocast::v1::ClientMessage make_stroke(const StrokeSpec& spec, const fluocast::v1::Camera& camera);

}  // namespace fluocast::test
