#pragma once
// One WebSocket client (internal to net/). Owns the socket, a session::Client and the outbound
// queue: one write in flight; control messages in order, bounded (a client whose backlog exceeds
// the bound is disconnected rather than buffered without limit); a queued frame is replaced by a
// newer frame of the same view (latest wins). Reads go through read_some so an oversized message
// is discarded chunk by chunk and answered with an Error instead of killing the connection.
// The same class serves plain TCP and direct TLS (--tls-cert/--tls-key): `Stream` is the layer
// below the WebSocket (instantiated in ws_connection.cpp for exactly those two).
#include <cstddef>
#include <deque>
#include <memory>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/ssl/ssl_stream.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>
#include <boost/beast/websocket/stream.hpp>

#include "net/address_limiter.hpp"
#include "net/server.hpp"
#include "session/client.hpp"

namespace fluocast::net {

template <class Stream>
class BasicWsConnection : public session::ClientSink, public std::enable_shared_from_this<BasicWsConnection<Stream>> {
 public:
  BasicWsConnection(Stream&& stream, session::SessionRegistry& registry, const WebSocketLimits& limits,
                    std::unique_ptr<AddressLimiter::Slot> slot);
  ~BasicWsConnection() override;

  // Completes the upgrade for `request` and starts reading.
  void run(boost::beast::http::request<boost::beast::http::string_body> request);

  void send(session::OutboundMessage message) override;
  void close() override;

 private:
  void on_accept(boost::beast::error_code ec);
  void do_read();
  void on_read(boost::beast::error_code ec, std::size_t bytes);
  void enqueue(session::OutboundMessage message);
  void do_write();
  void on_write(boost::beast::error_code ec, std::size_t bytes);
  void shut_down(const char* reason);

  boost::beast::websocket::stream<Stream> ws_;
  const WebSocketLimits limits_;
  session::SessionRegistry& registry_;
  std::unique_ptr<AddressLimiter::Slot> slot_;
  std::unique_ptr<session::Client> client_;
  boost::beast::flat_buffer buffer_;
  std::size_t message_bytes_ = 0;
  bool discarding_ = false;
  std::deque<session::OutboundMessage> queue_;
  std::size_t queued_controls_ = 0;
  std::size_t queued_bytes_ = 0;
  bool writing_ = false;
  bool closed_ = false;
};

using WsConnection = BasicWsConnection<boost::beast::tcp_stream>;
using TlsWsConnection = BasicWsConnection<boost::beast::ssl_stream<boost::beast::tcp_stream>>;

}  // namespace fluocast::net
