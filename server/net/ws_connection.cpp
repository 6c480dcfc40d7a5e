#include "net/ws_connection.hpp"

#include <array>
#include <string>
#include <string_view>

#include <boost/asio/buffer.hpp>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/core/buffers_to_string.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>

#include "session/log.hpp"

namespace fluocast::net {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;

namespace {
constexpr std::size_t kReadChunk = 16 * 1024;

bool is_expected_close(const beast::error_code& ec) {
  return ec == websocket::error::closed || ec == asio::error::operation_aborted || ec == asio::error::eof ||
         ec == asio::error::connection_reset || ec == beast::error::timeout;
}
}  // namespace

template <class Stream>
BasicWsConnection<Stream>::BasicWsConnection(Stream&& stream, session::SessionRegistry& registry,
                                             const WebSocketLimits& limits, std::unique_ptr<AddressLimiter::Slot> slot)
    : ws_(std::move(stream)), limits_(limits), registry_(registry), slot_(std::move(slot)) {}

template <class Stream>
BasicWsConnection<Stream>::~BasicWsConnection() = default;

template <class Stream>
void BasicWsConnection<Stream>::run(beast::http::request<beast::http::string_body> request) {
  client_ = std::make_unique<session::Client>(registry_, this->weak_from_this(), limits_.client);
  websocket::stream_base::timeout timeout = websocket::stream_base::timeout::suggested(beast::role_type::server);
  timeout.idle_timeout = limits_.idle_timeout;
  timeout.keep_alive_pings = true;
  ws_.set_option(timeout);
  ws_.set_option(websocket::stream_base::decorator(
      [](websocket::response_type& res) { res.set(beast::http::field::server, "fluocast"); }));
  ws_.read_message_max(limits_.close_message_bytes);
  ws_.binary(true);
  // Get off the HTTP connection's call stack before the handshake.
  asio::dispatch(ws_.get_executor(), [self = this->shared_from_this(), request = std::move(request)]() mutable {
    self->ws_.async_accept(request, [self](beast::error_code ec) { self->on_accept(ec); });
  });
}

template <class Stream>
void BasicWsConnection<Stream>::on_accept(beast::error_code ec) {
  if (ec) {
    session::log(session::LogLevel::kInfo, "net", "websocket handshake failed", {{"detail", ec.message()}});
    shut_down("handshake failed");
    return;
  }
  do_read();
}

template <class Stream>
void BasicWsConnection<Stream>::do_read() {
  ws_.async_read_some(buffer_, kReadChunk, [self = this->shared_from_this()](beast::error_code ec, std::size_t bytes) {
    self->on_read(ec, bytes);
  });
}

template <class Stream>
void BasicWsConnection<Stream>::on_read(beast::error_code ec, std::size_t bytes) {
  if (ec) {
    if (!is_expected_close(ec)) {
      session::log(session::LogLevel::kInfo, "net", "websocket read ended", {{"detail", ec.message()}});
    }
    shut_down("read ended");
    return;
  }
  message_bytes_ += bytes;
  if (discarding_ || buffer_.size() > limits_.max_message_bytes) {
    // Too large for us: keep reading the rest of the message but hold none of it.
    discarding_ = true;
    buffer_.consume(buffer_.size());
  }
  if (ws_.is_message_done()) {
    if (discarding_) {
      client_->on_oversized(message_bytes_, limits_.max_message_bytes);
    } else if (!ws_.got_binary()) {
      client_->on_text_message();
    } else {
      const auto data = buffer_.data();
      client_->on_message(std::string_view(static_cast<const char*>(data.data()), data.size()));
    }
    buffer_.consume(buffer_.size());
    message_bytes_ = 0;
    discarding_ = false;
  }
  if (!closed_) do_read();
}

template <class Stream>
void BasicWsConnection<Stream>::send(session::OutboundMessage message) {
  asio::post(ws_.get_executor(), [self = this->shared_from_this(), message = std::move(message)]() mutable {
    self->enqueue(std::move(message));
  });
}

template <class Stream>
void BasicWsConnection<Stream>::close() {
  asio::post(ws_.get_executor(), [self = this->shared_from_this()] { self->shut_down("closed by server"); });
}

template <class Stream>
void BasicWsConnection<Stream>::enqueue(session::OutboundMessage message) {
  if (closed_) return;
  if (message.kind == session::OutboundMessage::Kind::kFrame) {
    // Latest wins: replace a frame of the same view that is queued but not being written.
    for (std::size_t i = writing_ ? 1 : 0; i < queue_.size(); ++i) {
      auto& queued = queue_[i];
      if (queued.kind == session::OutboundMessage::Kind::kFrame && queued.view_id == message.view_id) {
        queued_bytes_ -= queued.size();
        queued_bytes_ += message.size();
        queued = std::move(message);
        return;
      }
    }
  } else {
    ++queued_controls_;
  }
  queued_bytes_ += message.size();
  queue_.push_back(std::move(message));
  if (queued_controls_ > limits_.max_control_backlog || queued_bytes_ > limits_.max_backlog_bytes) {
    session::log(session::LogLevel::kWarning, "net", "client too slow, disconnecting",
                 {{"client", std::to_string(client_ ? client_->id() : 0)},
                  {"queued_bytes", std::to_string(queued_bytes_)}});
    shut_down("backlog exceeded");
    return;
  }
  if (!writing_) do_write();
}

template <class Stream>
void BasicWsConnection<Stream>::do_write() {
  writing_ = true;
  const auto& front = queue_.front();
  const std::array<asio::const_buffer, 3> buffers{
      asio::const_buffer(front.head.data(), front.head_size),
      front.parts[0] ? asio::buffer(*front.parts[0]) : asio::const_buffer(),
      front.parts[1] ? asio::buffer(*front.parts[1]) : asio::const_buffer(),
  };
  ws_.async_write(buffers, [self = this->shared_from_this()](beast::error_code ec, std::size_t bytes) {
    self->on_write(ec, bytes);
  });
}

template <class Stream>
void BasicWsConnection<Stream>::on_write(beast::error_code ec, std::size_t /*bytes*/) {
  writing_ = false;
  if (ec) {
    if (!is_expected_close(ec)) {
      session::log(session::LogLevel::kInfo, "net", "websocket write failed", {{"detail", ec.message()}});
    }
    shut_down("write failed");
    return;
  }
  if (queue_.empty()) return;  // shut_down cleared it meanwhile
  auto& sent = queue_.front();
  if (sent.kind == session::OutboundMessage::Kind::kControl) --queued_controls_;
  queued_bytes_ -= sent.size();
  queue_.pop_front();
  if (!queue_.empty() && !closed_) do_write();
}

template <class Stream>
void BasicWsConnection<Stream>::shut_down(const char* /*reason*/) {
  if (closed_) return;
  closed_ = true;
  if (client_) client_->on_closed();
  // Closing the socket ends the pending read and write; their handlers release this object.
  beast::error_code ignored;
  beast::get_lowest_layer(ws_).socket().shutdown(asio::ip::tcp::socket::shutdown_both, ignored);
  beast::get_lowest_layer(ws_).socket().close(ignored);
  if (!writing_) {
    queue_.clear();
    queued_controls_ = 0;
    queued_bytes_ = 0;
  }
}

template class BasicWsConnection<beast::tcp_stream>;
template class BasicWsConnection<beast::ssl_stream<beast::tcp_stream>>;

}  // namespace fluocast::net
