#include "ws_test_client.hpp"

#include <algorithm>
#include <cmath>

#include <deque>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace fluocast::test {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

struct WsTestClient::Impl {
  asio::io_context io;
  websocket::stream<beast::tcp_stream> ws{io};
  beast::flat_buffer buffer;
  std::deque<fluocast::v1::ServerMessage> inbox;
  bool reading = false;
  bool open = false;
  std::size_t bytes = 0;

  void start_read() {
    if (reading || !open) return;
    reading = true;
    ws.async_read(buffer, [this](beast::error_code ec, std::size_t n) {
      reading = false;
      if (ec) {
        open = false;
        return;
      }
      bytes += n;
      fluocast::v1::ServerMessage message;
      const auto data = buffer.data();
      if (message.ParseFromArray(data.data(), static_cast<int>(data.size()))) inbox.push_back(std::move(message));
      buffer.consume(buffer.size());
      start_read();
    });
  }
};

WsTestClient::WsTestClient(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

WsTestClient::~WsTestClient() {
  beast::error_code ignored;
  beast::get_lowest_layer(impl_->ws).socket().close(ignored);
  impl_->io.restart();
  impl_->io.run_for(std::chrono::milliseconds(100));
}

core::Result<std::unique_ptr<WsTestClient>> WsTestClient::connect(const std::string& host, std::uint16_t port,
                                                                  const std::string& origin,
                                                                  const std::string& target) {
  auto impl = std::make_unique<Impl>();
  beast::error_code ec;
  tcp::resolver resolver(impl->io);
  const auto endpoints = resolver.resolve(host, std::to_string(port), ec);
  if (ec) return core::make_error(core::ErrorCode::kIo, "resolve: " + ec.message());
  beast::get_lowest_layer(impl->ws).connect(endpoints, ec);
  if (ec) return core::make_error(core::ErrorCode::kIo, "connect: " + ec.message());
  impl->ws.set_option(websocket::stream_base::decorator([origin](websocket::request_type& req) {
    if (!origin.empty()) req.set(beast::http::field::origin, origin);
  }));
  impl->ws.binary(true);
  impl->ws.read_message_max(64 * 1024 * 1024);
  impl->ws.handshake(host + ":" + std::to_string(port), target, ec);
  if (ec) return core::make_error(core::ErrorCode::kPermissionDenied, "handshake: " + ec.message());
  impl->open = true;
  return std::unique_ptr<WsTestClient>(new WsTestClient(std::move(impl)));
}

bool WsTestClient::send(const fluocast::v1::ClientMessage& message) {
  std::string bytes;
  message.SerializeToString(&bytes);
  return send_bytes(bytes, true);
}

bool WsTestClient::send_bytes(const std::string& bytes, bool binary) {
  if (!impl_->open) return false;
  beast::error_code ec;
  impl_->ws.binary(binary);
  impl_->ws.write(asio::buffer(bytes), ec);
  impl_->ws.binary(true);
  if (ec) impl_->open = false;
  return !ec;
}

std::optional<fluocast::v1::ServerMessage> WsTestClient::receive(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (impl_->inbox.empty()) {
    impl_->start_read();
    if (!impl_->reading) return std::nullopt;  // closed
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return std::nullopt;
    impl_->io.restart();
    impl_->io.run_one_for(deadline - now);
  }
  auto message = std::move(impl_->inbox.front());
  impl_->inbox.pop_front();
  return message;
}

std::optional<fluocast::v1::ServerMessage> WsTestClient::receive_until(
    const std::function<bool(const fluocast::v1::ServerMessage&)>& match, std::chrono::milliseconds timeout,
    const std::function<void(const fluocast::v1::ServerMessage&)>& skipped) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return std::nullopt;
    auto message = receive(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now));
    if (!message) return std::nullopt;
    if (match(*message)) return message;
    if (skipped) skipped(*message);
  }
}

bool WsTestClient::is_open() const { return impl_->open; }
std::size_t WsTestClient::bytes_received() const { return impl_->bytes; }

void WsTestClient::shrink_receive_buffer(int bytes) {
  beast::error_code ignored;
  beast::get_lowest_layer(impl_->ws).socket().set_option(asio::socket_base::receive_buffer_size(bytes), ignored);
}

core::Result<HttpResult> http_get(const std::string& host, std::uint16_t port, const std::string& raw_target,
                                  const std::vector<std::string>& headers) {
  asio::io_context io;
  beast::tcp_stream stream(io);
  beast::error_code ec;
  tcp::resolver resolver(io);
  const auto endpoints = resolver.resolve(host, std::to_string(port), ec);
  if (ec) return core::make_error(core::ErrorCode::kIo, "resolve: " + ec.message());
  stream.connect(endpoints, ec);
  if (ec) return core::make_error(core::ErrorCode::kIo, "connect: " + ec.message());
  std::string request = "GET " + raw_target + " HTTP/1.1\r\nHost: " + host + ":" + std::to_string(port) +
                        "\r\nConnection: close\r\n";
  for (const auto& h : headers) request += h + "\r\n";
  request += "\r\n";
  asio::write(stream.socket(), asio::buffer(request), ec);
  if (ec) return core::make_error(core::ErrorCode::kIo, "write: " + ec.message());
  beast::flat_buffer buffer;
  beast::http::response_parser<beast::http::string_body> parser;
  parser.body_limit(64 * 1024 * 1024);
  beast::http::read(stream, buffer, parser, ec);
  if (ec) return core::make_error(core::ErrorCode::kIo, "read: " + ec.message());
  HttpResult result;
  const auto& response = parser.get();
  result.status = static_cast<int>(response.result_int());
  result.content_type = std::string(response[beast::http::field::content_type]);
  result.body = response.body();
  return result;
}

fluocast::v1::ClientMessage make_frame_ack(std::uint64_t seq, const fluocast::v1::Frame& frame) {
  fluocast::v1::ClientMessage m;
  m.set_seq(seq);
  m.mutable_frame_ack()->set_view_id(frame.view_id());
  m.mutable_frame_ack()->set_seq(frame.seq());
  return m;
}

fluocast::v1::ClientMessage make_turned_camera(std::uint64_t seq, const fluocast::v1::Camera& start, double yaw) {
  fluocast::v1::ClientMessage m;
  m.set_seq(seq);
  *m.mutable_camera() = start;
  const auto& q = start.orientation();
  // q * rotation(yaw about y): (w1w2 - v1.v2, w1 v2 + w2 v1 + v1 x v2) with v2 = (0, s, 0).
  const double c = std::cos(yaw / 2), s = std::sin(yaw / 2);
  auto* o = m.mutable_camera()->mutable_orientation();
  o->set_w(q.w() * c - q.y() * s);
  o->set_x(q.x() * c - q.z() * s);
  o->set_y(q.y() * c + q.w() * s);
  o->set_z(q.z() * c + q.x() * s);
  return m;
}

fluocast::v1::ClientMessage make_stroke(const StrokeSpec& spec, const fluocast::v1::Camera& camera) {
  fluocast::v1::ClientMessage m;
  m.set_seq(spec.seq);
  auto* b = m.mutable_brush();
  b->set_channel_index(0);
  b->set_type(spec.type);
  b->set_stroke_id(spec.stroke_id);
  b->mutable_settings()->set_inner_radius_px(static_cast<float>(spec.inner_radius_px));
  b->mutable_settings()->set_outer_radius_px(static_cast<float>(spec.outer_radius_px));
  b->mutable_settings()->set_seed_threshold(0.05f);
  b->mutable_settings()->set_iterations(12);
  b->mutable_settings()->set_scale_iterations_with_size(false);
  *b->mutable_camera() = camera;
  b->mutable_viewport()->set_width(static_cast<std::uint32_t>(spec.view));
  b->mutable_viewport()->set_height(static_cast<std::uint32_t>(spec.view));
  const int last = std::max(spec.points - 1, 1);
  for (int i = 0; i < spec.points; ++i) {
    auto* pt = b->add_points();
    pt->set_x(static_cast<float>(spec.x0 + (spec.x1 - spec.x0) * i / last));
    pt->set_y(0.5f);
    pt->set_pressure(0.5f);
  }
  return m;
}

core::Result<JoinedClient> join_session(std::uint16_t port, const JoinRequest& request) {
  auto client = WsTestClient::connect("127.0.0.1", port);
  if (!client) return client.error();
  fluocast::v1::ClientMessage hello;
  hello.set_seq(1);
  hello.mutable_hello()->set_session_id(request.session_id);
  hello.mutable_hello()->set_token(request.token);
  if (!request.client_name.empty()) hello.mutable_hello()->set_client_name(request.client_name);
  hello.mutable_hello()->mutable_viewport()->set_width(static_cast<std::uint32_t>(request.width));
  hello.mutable_hello()->mutable_viewport()->set_height(static_cast<std::uint32_t>(request.height));
  if (!(*client)->send(hello)) return core::make_error(core::ErrorCode::kIo, "Hello not sent");
  auto reply = (*client)->receive_until(
      [](const fluocast::v1::ServerMessage& m) { return m.has_welcome() || m.has_error(); }, std::chrono::seconds(30));
  if (!reply) return core::make_error(core::ErrorCode::kIo, "no Welcome within 30 s");
  if (reply->has_error()) {
    return core::make_error(core::ErrorCode::kPermissionDenied,
                            "refused: " + reply->error().code() + ": " + reply->error().message());
  }
  return JoinedClient{std::move(*client), reply->welcome()};
}

}  // namespace fluocast::test
