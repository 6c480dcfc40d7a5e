#include "net/server.hpp"

#include <algorithm>
#include <cctype>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl/ssl_stream.hpp>
#include <boost/beast/websocket/rfc6455.hpp>

#include "net/address_limiter.hpp"
#include "net/static_files.hpp"
#include "net/ws_connection.hpp"
#include "session/dataset_catalog.hpp"
#include "session/download_store.hpp"
#include "session/log.hpp"
#include "core/json_text.hpp"

namespace fluocast::net {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

namespace {


std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::string_view path_of(std::string_view target) { return target.substr(0, target.find_first_of("?#")); }

}  // namespace

struct Server::Impl : std::enable_shared_from_this<Server::Impl> {
  Impl(asio::io_context& io_context, ServerOptions server_options, session::SessionRegistry& session_registry)
      : io(io_context),
        options(std::move(server_options)),
        registry(session_registry),
        acceptor(asio::make_strand(io_context)),
        limiter(std::make_shared<AddressLimiter>(options.max_connections_per_address)) {}

  void do_accept();
  http::message_generator handle(const http::request<http::string_body>& request) const;
  http::message_generator text_response(const http::request<http::string_body>& request, http::status status,
                                        std::string_view content_type, std::string body) const;
  bool origin_allowed(const http::request<http::string_body>& request) const;
  std::string metrics() const;
  http::message_generator api(const http::request<http::string_body>& request, std::string_view path) const;
  http::message_generator download(const http::request<http::string_body>& request, std::string_view token) const;

  asio::io_context& io;
  const ServerOptions options;
  session::SessionRegistry& registry;
  std::optional<StaticFiles> static_files;
  std::optional<asio::ssl::context> tls;  // set when --tls-cert/--tls-key are given
  tcp::acceptor acceptor;
  std::shared_ptr<AddressLimiter> limiter;
  std::uint16_t port = 0;
};

namespace {

using TlsStream = beast::ssl_stream<beast::tcp_stream>;

// One HTTP connection over plain TCP (Stream = tcp_stream) or direct TLS (Stream = TlsStream).
template <class Stream>
class HttpConnection : public std::enable_shared_from_this<HttpConnection<Stream>> {
  static constexpr bool kTls = std::is_same_v<Stream, TlsStream>;

 public:
  template <class... StreamArgs>
  HttpConnection(std::shared_ptr<Server::Impl> server, std::unique_ptr<AddressLimiter::Slot> slot, StreamArgs&&... args)
      : stream_(std::forward<StreamArgs>(args)...), server_(std::move(server)), slot_(std::move(slot)) {}

  void run() {
    asio::dispatch(stream_.get_executor(), [self = this->shared_from_this()] {
      if constexpr (kTls) {
        beast::get_lowest_layer(self->stream_).expires_after(self->server_->options.http_timeout);
        self->stream_.async_handshake(asio::ssl::stream_base::server, [self](beast::error_code ec) {
          if (ec) return;  // not TLS, or a failed handshake: nothing to answer over
          self->do_read();
        });
      } else {
        self->do_read();
      }
    });
  }

 private:
  void shutdown_send() {
    beast::error_code ec;
    if constexpr (kTls) {
      beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(5));
      stream_.async_shutdown([self = this->shared_from_this()](beast::error_code) {});
    } else {
      stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    }
  }

  void do_read() {
    parser_.emplace();
    parser_->body_limit(server_->options.max_request_body);
    parser_->header_limit(16 * 1024);
    beast::get_lowest_layer(stream_).expires_after(server_->options.http_timeout);
    http::async_read(stream_, buffer_, *parser_, [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
      self->on_read(ec);
    });
  }

  void on_read(beast::error_code ec) {
    if (ec == http::error::end_of_stream) {
      shutdown_send();
      return;
    }
    if (ec) {
      if (ec != beast::error::timeout && ec != asio::error::operation_aborted && ec != asio::error::connection_reset) {
        // Malformed requests get a 400 where the parser got far enough to know it was HTTP.
        if (ec.category() == http::make_error_code(http::error::bad_target).category()) {
          http::request<http::string_body> bad;
          write(server_->text_response(bad, http::status::bad_request, "text/plain", "bad request\n"), false);
        }
      }
      return;
    }
    auto request = parser_->release();
    if (beast::websocket::is_upgrade(request)) {
      if (path_of(request.target()) != "/ws") {
        write(server_->text_response(request, http::status::not_found, "text/plain", "no websocket here\n"), false);
        return;
      }
      if (!server_->origin_allowed(request)) {
        session::log(session::LogLevel::kWarning, "net", "websocket origin refused",
                     {{"origin", std::string(request[http::field::origin])}});
        write(server_->text_response(request, http::status::forbidden, "text/plain", "origin not allowed\n"), false);
        return;
      }
      beast::get_lowest_layer(stream_).expires_never();
      if constexpr (kTls) {
        auto ws = std::make_shared<TlsWsConnection>(std::move(stream_), server_->registry, server_->options.websocket,
                                                    std::move(slot_));
        ws->run(std::move(request));
      } else {
        auto ws = std::make_shared<WsConnection>(beast::tcp_stream(stream_.release_socket()), server_->registry,
                                                 server_->options.websocket, std::move(slot_));
        ws->run(std::move(request));
      }
      return;
    }
    const bool keep_alive = request.keep_alive();
    if (path_of(request.target()) == "/api/datasets") return list_datasets(std::move(request));
    write(server_->handle(request), keep_alive);
  }

  // GET /api/datasets: the listing reads file metadata, so it runs on the catalog's thread and
  // the response is written from this connection's strand when it is ready. Any role's token of
  // any live session may list (dataset names are not public).
  void list_datasets(http::request<http::string_body> request) {
    const bool keep_alive = request.keep_alive();
    auto reply = [&](http::status status, std::string body) {
      write(server_->text_response(request, status, "application/json", std::move(body)), keep_alive);
    };
    if (request.method() != http::verb::get) return reply(http::status::method_not_allowed, "{\"error\":\"method_not_allowed\"}\n");
    constexpr std::string_view kBearer = "Bearer ";
    const std::string_view authorization = request[http::field::authorization];
    if (!authorization.starts_with(kBearer) || !server_->registry.token_is_valid(authorization.substr(kBearer.size()))) {
      return reply(http::status::unauthorized, "{\"error\":\"unauthorized\"}\n");
    }
    if (server_->options.datasets == nullptr) {
      return reply(http::status::ok, session::listing_to_json(session::CatalogListing{}));
    }
    auto shared_request = std::make_shared<http::request<http::string_body>>(std::move(request));
    const bool queued = server_->options.datasets->list_async(
        [self = this->shared_from_this(), shared_request, keep_alive](session::CatalogListing listing) {
          std::string body = session::listing_to_json(listing);
          asio::post(self->stream_.get_executor(), [self, shared_request, keep_alive, body = std::move(body)]() mutable {
            self->write(self->server_->text_response(*shared_request, http::status::ok, "application/json", std::move(body)),
                        keep_alive);
          });
        });
    if (!queued) {
      write(server_->text_response(*shared_request, http::status::service_unavailable, "application/json",
                                   "{\"error\":\"busy\"}\n"),
            keep_alive);
    }
  }

  void write(http::message_generator message, bool keep_alive) {
    beast::async_write(stream_, std::move(message),
                       [self = this->shared_from_this(), keep_alive](beast::error_code ec, std::size_t) {
                         if (ec) return;
                         if (!keep_alive) {
                           self->shutdown_send();
                           return;
                         }
                         self->do_read();
                       });
  }

  Stream stream_;
  beast::flat_buffer buffer_{16 * 1024};
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<Server::Impl> server_;
  std::unique_ptr<AddressLimiter::Slot> slot_;
};

}  // namespace

void Server::Impl::do_accept() {
  acceptor.async_accept(asio::make_strand(io), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec == asio::error::operation_aborted) return;  // stopped
      session::log(session::LogLevel::kWarning, "net", "accept failed", {{"detail", ec.message()}});
      self->do_accept();
      return;
    }
    beast::error_code remote_ec;
    const auto remote = socket.remote_endpoint(remote_ec);
    const std::string address = remote_ec ? std::string("unknown") : remote.address().to_string();
    auto slot = self->limiter->try_acquire(address);
    if (!slot) {
      session::log(session::LogLevel::kWarning, "net", "too many connections from one address", {{"address", address}});
      socket.close(remote_ec);
    } else if (self->tls) {
      std::make_shared<HttpConnection<TlsStream>>(self, std::move(slot), std::move(socket), *self->tls)->run();
    } else {
      std::make_shared<HttpConnection<beast::tcp_stream>>(self, std::move(slot), std::move(socket))->run();
    }
    self->do_accept();
  });
}

bool Server::Impl::origin_allowed(const http::request<http::string_body>& request) const {
  const auto origin_field = request.find(http::field::origin);
  if (origin_field == request.end()) return true;
  const std::string origin = lower(origin_field->value());
  if (!options.allowed_origins.empty()) {
    return std::any_of(options.allowed_origins.begin(), options.allowed_origins.end(),
                       [&](const std::string& allowed) { return lower(allowed) == origin; });
  }
  // Same host: the Origin's authority must equal the Host header.
  const auto scheme_end = origin.find("://");
  if (scheme_end == std::string::npos) return false;
  const std::string authority = origin.substr(scheme_end + 3);
  return !authority.empty() && authority == lower(request[http::field::host]);
}

http::message_generator Server::Impl::text_response(const http::request<http::string_body>& request,
                                                    http::status status, std::string_view content_type,
                                                    std::string body) const {
  http::response<http::string_body> response{status, request.version() == 0 ? 11 : request.version()};
  response.set(http::field::server, "fluocast");
  response.set(http::field::content_type, content_type);
  response.set(http::field::cache_control, "no-store");
  response.set("X-Content-Type-Options", "nosniff");
  response.keep_alive(request.keep_alive());
  response.body() = std::move(body);
  response.prepare_payload();
  if (request.method() == http::verb::head) response.body().clear();
  return response;
}

std::string Server::Impl::metrics() const {
  const auto totals = registry.totals();
  std::string out;
  auto metric = [&](const char* name, const char* type, const char* help, std::uint64_t value) {
    out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" + name + " " +
           std::to_string(value) + "\n";
  };
  metric("fluocast_sessions", "gauge", "Live sessions.", registry.session_count());
  metric("fluocast_clients", "gauge", "Connected clients in sessions.", totals.clients);
  metric("fluocast_renders_submitted_total", "counter", "Render jobs submitted by live sessions.",
         totals.renders_submitted);
  metric("fluocast_frames_encoded_total", "counter", "Frames encoded by live sessions.", totals.frames_encoded);
  metric("fluocast_frames_sent_total", "counter", "Frames handed to client connections.", totals.frames_sent);
  metric("fluocast_frames_duplicate_total", "counter", "Encoded frames not sent because the bytes were unchanged.",
         totals.duplicate_frames);
  metric("fluocast_frames_dropped_total", "counter",
         "Frames replaced by a newer one for a client whose ack window was full.", totals.frames_superseded);
  if (const render::RenderThread* renderer = registry.renderer()) {
    // Streamed channels (issue #9 p3): the host brick cache and the brick loader.
    const render::RenderStats r = renderer->stats();
    metric("fluocast_host_brick_reads_total", "counter", "Bricks of streamed channels read from disk.", r.host_brick_reads);
    metric("fluocast_host_brick_read_errors_total", "counter", "Brick reads that failed (their frames failed).",
           r.host_brick_read_errors);
    metric("fluocast_host_brick_bytes", "gauge", "Host bytes held by the streamed-brick cache.", r.host_brick_bytes);
    metric("fluocast_host_brick_peak_bytes", "gauge", "Most host bytes the streamed-brick cache held (reads in flight included).",
           r.host_brick_peak_bytes);
    metric("fluocast_brick_loader_requests_total", "counter", "Brick reads queued on the brick loader.",
           r.brick_loader_requests);
    metric("fluocast_brick_loader_prefetch_hits_total", "counter", "Bricks read ahead and ready when drawn.",
           r.brick_loader_prefetch_hits);
    metric("fluocast_brick_loader_drops_total", "counter", "Stale brick requests dropped (newer frame, volume gone).",
           r.brick_loader_drops);
    metric("fluocast_brick_loader_waits_total", "counter", "Times the render thread waited for a brick read.",
           r.brick_loader_waits);
    metric("fluocast_brick_loader_wait_microseconds_total", "counter", "Time the render thread waited for brick reads.",
           r.brick_loader_wait_us);
    // GPU memory under --gpu-budget-mb (issue #9 p1, p3): whole-volume textures and bricks.
    metric("fluocast_gpu_texture_bytes", "gauge", "GPU bytes held by whole-volume textures.", r.texture_bytes);
    metric("fluocast_gpu_brick_bytes", "gauge", "GPU bytes held by volume bricks.", r.brick_bytes);
    metric("fluocast_gpu_brick_peak_bytes", "gauge", "Most GPU bytes ever held by volume bricks.", r.brick_peak_bytes);
    metric("fluocast_bricked_frames_total", "counter", "Frames drawn brick by brick.", r.bricked_frames);
    metric("fluocast_brick_uploads_total", "counter", "Bricks uploaded to the GPU.", r.brick_uploads);
    metric("fluocast_brick_evictions_total", "counter", "Bricks dropped from GPU memory by the budget.", r.brick_evictions);
    metric("fluocast_brick_texture_reuses_total", "counter", "Brick uploads into an evicted brick's texture.",
           r.brick_texture_reuses);
    metric("fluocast_occupancy_builds_total", "counter",
           "Empty-space occupancy grids derived under the transfer functions.", r.occupancy_builds);
    metric("fluocast_occupancy_reuses_total", "counter",
           "Skipping passes that kept the occupancy grid (nothing it depends on changed).", r.occupancy_reuses);
    metric("fluocast_bricks_culled_total", "counter", "Bricks empty under the transfer function or off screen (never uploaded).",
           r.bricks_culled);
    metric("fluocast_coarse_frames_total", "counter", "Interactive frames drawn from a coarser pyramid level.",
           r.coarse_frames);
  }
  if (session::DatasetCatalog* catalog = registry.catalog()) {
    // The host timepoint cache (--cache-mb) shared by every session.
    const io::DatasetStore::Stats c = catalog->store().stats();
    metric("fluocast_timepoint_cache_bytes", "gauge", "Host bytes held by decoded timepoints.", c.cached_bytes);
    metric("fluocast_timepoint_cache_budget_bytes", "gauge", "The host timepoint cache's budget (--cache-mb).",
           c.budget_bytes);
  }
  registry.metrics().write_prometheus(out);  // render / encode / input-to-frame / size histograms
  return out;
}

// GET /api/downloads/TOKEN: a still or movie the session published for its client (issue #7). The
// token is the only credential (128 random bits, one use, minutes of life); the file is unlinked
// as soon as it is open, so it is served once and never lingers.
http::message_generator Server::Impl::download(const http::request<http::string_body>& request,
                                               std::string_view token) const {
  auto not_found = [&] {
    return text_response(request, http::status::not_found, "application/json", "{\"error\":\"not_found\"}\n");
  };
  if (request.method() != http::verb::get) {
    return text_response(request, http::status::method_not_allowed, "text/plain", "method not allowed\n");
  }
  session::DownloadStore* store = registry.downloads();
  if (store == nullptr || token.empty() || token.size() > 64) return not_found();
  auto taken = store->take(token);
  if (!taken) return not_found();
  http::file_body::value_type body;
  beast::error_code ec;
  body.open(taken->path.c_str(), beast::file_mode::scan, ec);
  std::error_code removed;
  std::filesystem::remove(taken->path, removed);
  if (ec) return not_found();
  const auto size = body.size();
  http::response<http::file_body> response{std::piecewise_construct, std::make_tuple(std::move(body)),
                                           std::make_tuple(http::status::ok, request.version())};
  response.set(http::field::server, "fluocast");
  response.set(http::field::content_type, taken->content_type);
  response.set(http::field::content_disposition, "attachment; filename=\"" + taken->file_name + "\"");
  response.set(http::field::cache_control, "no-store");
  response.set("X-Content-Type-Options", "nosniff");
  response.content_length(size);
  response.keep_alive(request.keep_alive());
  return response;
}

// GET /api/sessions/ID/links with `Authorization: Bearer OWNER_TOKEN`: the viewer and controller
// share links. Unknown sessions and wrong tokens get the same 404, so ids cannot be probed.
http::message_generator Server::Impl::api(const http::request<http::string_body>& request,
                                          std::string_view path) const {
  constexpr std::string_view kDownloads = "/api/downloads/";
  if (path.starts_with(kDownloads)) return download(request, path.substr(kDownloads.size()));
  constexpr std::string_view kPrefix = "/api/sessions/";
  constexpr std::string_view kSuffix = "/links";
  auto not_found = [&] {
    return text_response(request, http::status::not_found, "application/json", "{\"error\":\"not_found\"}\n");
  };
  if (!path.starts_with(kPrefix) || !path.ends_with(kSuffix) || path.size() <= kPrefix.size() + kSuffix.size()) {
    return not_found();
  }
  const std::string_view id = path.substr(kPrefix.size(), path.size() - kPrefix.size() - kSuffix.size());
  const std::string_view authorization = request[http::field::authorization];
  constexpr std::string_view kBearer = "Bearer ";
  if (!authorization.starts_with(kBearer)) {
    return text_response(request, http::status::unauthorized, "application/json", "{\"error\":\"unauthorized\"}\n");
  }
  auto ticket = registry.find(id, authorization.substr(kBearer.size()));
  if (!ticket || ticket->role != session::Role::kOwner) return not_found();
  // Behind a TLS-terminating proxy (docs/deployment.md) the links must say https too.
  const bool https = tls.has_value() || lower(request["X-Forwarded-Proto"]) == "https";
  const std::string base = (https ? "https://" : "http://") + std::string(request[http::field::host]) +
                           "/?session=" + std::string(id) + "&token=";
  const auto& tokens = ticket->session->tokens();
  return text_response(request, http::status::ok, "application/json",
                       "{\"viewer\":\"" + core::json_escape(base + tokens.viewer) + "\",\"controller\":\"" +
                           core::json_escape(base + tokens.controller) + "\"}\n");
}

http::message_generator Server::Impl::handle(const http::request<http::string_body>& request) const {
  const std::string_view path = path_of(request.target());
  if (request.method() != http::verb::get && request.method() != http::verb::head) {
    return text_response(request, http::status::method_not_allowed, "text/plain", "method not allowed\n");
  }
  if (path == "/healthz") {
    std::string body = "{\"status\":\"ok\",\"version\":\"" + core::json_escape(options.health.version) + "\",\"platform\":\"" +
                       core::json_escape(options.health.platform) + "\",\"vendor\":\"" + core::json_escape(options.health.vendor) +
                       "\",\"renderer\":\"" + core::json_escape(options.health.renderer) +
                       "\",\"sessions\":" + std::to_string(registry.session_count()) +
                       ",\"clients\":" + std::to_string(registry.client_count()) + "}\n";
    return text_response(request, http::status::ok, "application/json", std::move(body));
  }
  if (path == "/metrics") return text_response(request, http::status::ok, "text/plain; version=0.0.4", metrics());
  if (path.starts_with("/api/")) return api(request, path);
  if (path == "/ws") {
    return text_response(request, http::status::upgrade_required, "text/plain", "WebSocket upgrade required\n");
  }
  if (!static_files) {
    return text_response(request, http::status::service_unavailable, "text/plain",
                         "fluocast: the web client is not built (run `npm run build` in web-client/)\n");
  }
  auto file = static_files->resolve(request.target());
  if (!file) {
    const bool escape = file.error().code == core::ErrorCode::kPermissionDenied;
    const bool malformed = file.error().code == core::ErrorCode::kInvalidArgument;
    return text_response(request,
                         escape      ? http::status::forbidden
                         : malformed ? http::status::bad_request
                                     : http::status::not_found,
                         "text/plain", escape ? "forbidden\n" : malformed ? "bad request\n" : "not found\n");
  }
  http::file_body::value_type body;
  beast::error_code ec;
  body.open(file->c_str(), beast::file_mode::scan, ec);
  if (ec) return text_response(request, http::status::not_found, "text/plain", "not found\n");
  const auto size = body.size();
  const std::string file_name = file->filename().string();
  const std::string_view type = StaticFiles::mime_type(file_name);
  auto set_headers = [&](auto& response) {
    response.set(http::field::server, "fluocast");
    response.set(http::field::content_type, type);
    response.set("X-Content-Type-Options", "nosniff");
    // Vite names assets by content hash; the HTML must always be revalidated.
    response.set(http::field::cache_control,
                 file_name == "index.html" ? "no-cache" : "public, max-age=3600");
    response.content_length(size);
    response.keep_alive(request.keep_alive());
  };
  if (request.method() == http::verb::head) {
    http::response<http::empty_body> response{http::status::ok, request.version()};
    set_headers(response);
    return response;
  }
  http::response<http::file_body> response{std::piecewise_construct, std::make_tuple(std::move(body)),
                                           std::make_tuple(http::status::ok, request.version())};
  set_headers(response);
  return response;
}

core::Result<std::unique_ptr<Server>> Server::start(asio::io_context& io, ServerOptions options,
                                                    session::SessionRegistry& registry) {
  std::optional<StaticFiles> static_files;
  if (options.web_root) {
    auto files = StaticFiles::open(*options.web_root);
    if (!files) return core::make_error(core::ErrorCode::kNotFound, "web root is not a directory");
    static_files = std::move(*files);
  }
  beast::error_code ec;
  const auto address = asio::ip::make_address(options.bind_address, ec);
  if (ec) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "bind address is not an IP address: " + options.bind_address);
  }
  if (options.tls_cert.has_value() != options.tls_key.has_value()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "--tls-cert and --tls-key go together");
  }
  std::optional<asio::ssl::context> tls;
  if (options.tls_cert) {
    tls.emplace(asio::ssl::context::tls_server);
    tls->set_options(asio::ssl::context::default_workarounds | asio::ssl::context::no_sslv2 |
                     asio::ssl::context::no_sslv3 | asio::ssl::context::no_tlsv1 | asio::ssl::context::no_tlsv1_1);
    beast::error_code tls_ec;
    tls->use_certificate_chain_file(options.tls_cert->string(), tls_ec);
    if (tls_ec) return core::make_error(core::ErrorCode::kInvalidArgument, "--tls-cert: not a readable PEM certificate chain");
    tls->use_private_key_file(options.tls_key->string(), asio::ssl::context::pem, tls_ec);
    if (tls_ec) return core::make_error(core::ErrorCode::kInvalidArgument, "--tls-key: not a readable PEM private key");
    if (SSL_CTX_check_private_key(tls->native_handle()) != 1) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "--tls-key does not match --tls-cert");
    }
  }
  auto impl = std::make_shared<Impl>(io, std::move(options), registry);
  impl->static_files = std::move(static_files);
  impl->tls = std::move(tls);
  const tcp::endpoint endpoint(address, impl->options.port);
  impl->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl->acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) impl->acceptor.bind(endpoint, ec);
  if (!ec) impl->acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    return core::make_error(core::ErrorCode::kIo, "cannot listen on " + impl->options.bind_address + ":" +
                                                      std::to_string(impl->options.port) + ": " + ec.message());
  }
  impl->port = impl->acceptor.local_endpoint().port();
  impl->do_accept();
  return std::unique_ptr<Server>(new Server(std::move(impl)));
}

Server::~Server() { stop(); }

std::uint16_t Server::port() const { return impl_->port; }

std::string Server::url() const {
  const auto address = impl_->acceptor.local_endpoint().address();
  const std::string host = address.is_v6() ? "[" + address.to_string() + "]" : address.to_string();
  return (impl_->tls ? "https://" : "http://") + host + ":" + std::to_string(impl_->port);
}

void Server::stop() {
  asio::post(impl_->acceptor.get_executor(), [impl = impl_] {
    beast::error_code ignored;
    impl->acceptor.close(ignored);
  });
}

}  // namespace fluocast::net
