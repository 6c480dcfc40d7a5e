#pragma once
// The HTTP + WebSocket front of fluocast (Boost.Beast): GET /healthz, the built web client as
// static files, and the /ws endpoint where each connection becomes a session::Client.
// The caller owns the io_context and runs it on as many threads as it likes; every connection
// runs on its own strand. start() binds and listens before returning, so port 0 yields the real
// ephemeral port through port().
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>

#include "core/result.hpp"
#include "session/client.hpp"
#include "session/dataset_catalog.hpp"
#include "session/session_registry.hpp"

namespace fluocast::net {

struct HealthInfo {
  std::string version;
  std::string platform;  // EGL platform: "device" or "surfaceless"
  std::string vendor;
  std::string renderer;
};

struct WebSocketLimits {
  std::size_t max_message_bytes = 64 * 1024;         // larger messages are discarded with an Error
  std::size_t close_message_bytes = 4 * 1024 * 1024;  // beyond this the connection is closed
  std::size_t max_control_backlog = 1024;             // queued control messages before closing
  std::size_t max_backlog_bytes = 32 * 1024 * 1024;
  std::chrono::seconds idle_timeout{60};              // no traffic (pings included) -> close
  session::ClientLimits client;
};

struct ServerOptions {
  std::string bind_address = "127.0.0.1";
  std::uint16_t port = 8080;
  std::optional<std::filesystem::path> web_root;  // nullopt: no web client (GET / explains)
  HealthInfo health;
  WebSocketLimits websocket;
  std::size_t max_request_body = 64 * 1024;
  std::chrono::seconds http_timeout{30};
  // Allowed WebSocket Origin values ("http://host:port"); empty = same host as the Host header.
  // Requests without Origin (non-browser clients) are allowed: tokens still guard the sessions.
  std::vector<std::string> allowed_origins;
  std::size_t max_connections_per_address = 64;
  // GET /api/datasets (with a valid session token) lists the data roots; null = no data roots.
  // Must outlive the server.
  session::DatasetCatalog* datasets = nullptr;
  // Direct TLS (both or neither): every connection speaks HTTPS / wss. nginx in front is the
  // recommended set-up (docs/deployment.md); this is for a single host without one.
  std::optional<std::filesystem::path> tls_cert;  // PEM certificate chain
  std::optional<std::filesystem::path> tls_key;   // PEM private key
};

class Server {
 public:
  static core::Result<std::unique_ptr<Server>> start(boost::asio::io_context& io, ServerOptions options,
                                                     session::SessionRegistry& registry);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  std::uint16_t port() const;
  std::string url() const;  // http://address:port (https:// with TLS)
  // Stops accepting new connections (existing ones end with the io_context).
  void stop();

  struct Impl;

 private:
  explicit Server(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<Impl> impl_;
};

}  // namespace fluocast::net
