#include "session/client.hpp"

#include <algorithm>
#include <atomic>

#include "session/wire_format.hpp"

namespace fluocast::session {

namespace v1 = fluocast::v1;

namespace {
std::atomic<ClientId> next_client_id{1};
constexpr std::uint32_t kProtocolVersion = 1;
constexpr std::size_t kMaxClientName = 64;
}  // namespace

Client::Client(SessionRegistry& registry, std::weak_ptr<ClientSink> sink, ClientLimits limits)
    : registry_(registry),
      sink_(std::move(sink)),
      limits_(limits),
      id_(next_client_id.fetch_add(1)),
      rate_tokens_(limits.message_burst),
      rate_refilled_(std::chrono::steady_clock::now()) {}

Client::~Client() { on_closed(); }

void Client::on_closed() {
  if (session_) {
    session_->leave(id_);
    session_.reset();
  }
}

void Client::send_error(core::ErrorCode code, std::string message, std::uint64_t request_seq) {
  if (auto sink = sink_.lock()) sink->send(error_message(core::make_error(code, std::move(message)), request_seq));
}

bool Client::take_rate_token() {
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - rate_refilled_).count();
  rate_refilled_ = now;
  rate_tokens_ = std::min(limits_.message_burst, rate_tokens_ + elapsed * limits_.messages_per_second);
  if (rate_tokens_ >= 1.0) {
    rate_tokens_ -= 1.0;
    return true;
  }
  // Tell the client once per second rather than once per dropped message.
  if (now - rate_error_sent_ > std::chrono::seconds(1)) {
    rate_error_sent_ = now;
    send_error(core::ErrorCode::kResourceExhausted, "too many messages; some were dropped", 0);
  }
  return false;
}

void Client::on_oversized(std::size_t bytes, std::size_t limit) {
  send_error(core::ErrorCode::kResourceExhausted,
             "message of " + std::to_string(bytes) + " bytes exceeds the limit of " + std::to_string(limit), 0);
}

void Client::on_text_message() {
  send_error(core::ErrorCode::kInvalidArgument, "expected a binary protobuf ClientMessage", 0);
}

void Client::on_message(std::string_view bytes) {
  if (!take_rate_token()) return;
  v1::ClientMessage message;
  if (!message.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) {
    send_error(core::ErrorCode::kInvalidArgument, "message is not a valid ClientMessage", 0);
    return;
  }
  const std::uint64_t seq = message.seq();
  if (message.msg_case() == v1::ClientMessage::MSG_NOT_SET) {
    send_error(core::ErrorCode::kInvalidArgument, "message has no content", seq);
    return;
  }
  if (session_) {
    session_->handle(id_, std::move(message));
    return;
  }
  switch (message.msg_case()) {
    case v1::ClientMessage::kHello: handle_hello(seq, message.hello()); break;
    case v1::ClientMessage::kPing: {
      v1::ServerMessage pong;
      pong.mutable_pong()->set_client_time_ms(message.ping().client_time_ms());
      if (auto sink = sink_.lock()) sink->send(control_message(pong));
      break;
    }
    default: send_error(core::ErrorCode::kPermissionDenied, "send Hello first", seq); break;
  }
}

void Client::handle_hello(std::uint64_t seq, const v1::Hello& hello) {
  if (hello.protocol_version() > kProtocolVersion) {
    send_error(core::ErrorCode::kUnsupported,
               "protocol version " + std::to_string(hello.protocol_version()) + " is not supported (server speaks 1)",
               seq);
    return;
  }
  if (hello.client_name().size() > kMaxClientName) {
    send_error(core::ErrorCode::kInvalidArgument, "client name is too long", seq);
    return;
  }
  auto ticket = hello.session_id().empty() ? registry_.create_session()
                                           : registry_.find(hello.session_id(), hello.token());
  if (!ticket) {
    send_error(ticket.error().code, ticket.error().message, seq);
    return;
  }
  auto sink = sink_.lock();
  if (!sink) return;
  JoinRequest request;
  request.id = id_;
  request.sink = std::move(sink);
  request.role = ticket->role;
  request.token = ticket->token;
  request.name = hello.client_name();
  if (hello.has_viewport()) request.viewport = std::pair(hello.viewport().width(), hello.viewport().height());
  request.hello_seq = seq;
  session_ = ticket->session;
  session_->join(std::move(request));
}

}  // namespace fluocast::session
