#pragma once
// One connected client as the session layer sees it: turns the transport's raw messages into
// protocol actions. Before Hello it only answers Hello and Ping; a Hello with an empty session id
// creates a session (this client becomes its owner), one with an id and token joins it. Malformed,
// oversized or too frequent messages get an Error and the client stays usable.
//
// Threading: the transport calls on_* from one thread at a time (its connection strand).
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string_view>

#include "session/outbound_message.hpp"
#include "session/session.hpp"
#include "session/session_registry.hpp"

namespace fluocast::session {

struct ClientLimits {
  double messages_per_second = 240.0;  // sustained rate; bursts up to `message_burst`
  double message_burst = 480.0;
};

class Client {
 public:
  Client(SessionRegistry& registry, std::weak_ptr<ClientSink> sink, ClientLimits limits = {});
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  void on_message(std::string_view bytes);
  void on_oversized(std::size_t bytes, std::size_t limit);
  void on_text_message();
  // The transport is gone: leave the session.
  void on_closed();

  ClientId id() const { return id_; }
  bool joined() const { return session_ != nullptr; }

 private:
  void handle_hello(std::uint64_t seq, const fluocast::v1::Hello& hello);
  void send_error(core::ErrorCode code, std::string message, std::uint64_t request_seq);
  bool take_rate_token();

  SessionRegistry& registry_;
  std::weak_ptr<ClientSink> sink_;
  ClientLimits limits_;
  const ClientId id_;
  std::shared_ptr<Session> session_;
  double rate_tokens_;
  std::chrono::steady_clock::time_point rate_refilled_;
  std::chrono::steady_clock::time_point rate_error_sent_{};
};

}  // namespace fluocast::session
