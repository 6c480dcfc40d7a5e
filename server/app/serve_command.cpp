// `fluocast serve`: wires the engine together and runs it until SIGINT/SIGTERM.
// Order matters: the io_context outlives everything that posts into it; at shutdown the network
// stops first, then the render thread and the encoders (their late callbacks only post into the
// stopped io_context), then the sessions.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <ostream>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>

#include "app/commands.hpp"
#include "app/serve_options.hpp"
#include "core/demo_dataset.hpp"
#include "session/dataset_catalog.hpp"
#include "io/io_thread_pool.hpp"
#include "io/open_dataset.hpp"
#include "net/server.hpp"
#include "render/render_thread.hpp"
#include "session/download_store.hpp"
#include "session/log.hpp"
#include "session/session_registry.hpp"
#include "session/mask_store.hpp"
#include "session/session_store.hpp"
#include "stream/encoder_pool.hpp"
#include "stream/movie_writer.hpp"

namespace fluocast::app {

namespace {

using session::LogLevel;
using session::log;

session::RegistryOptions registry_options(const ServeOptions& o) {
  session::RegistryOptions options;
  options.max_sessions = static_cast<std::size_t>(o.max_sessions);
  options.session.max_clients = static_cast<std::size_t>(o.max_clients_per_session);
  options.session.quality.frame_budget_ms = o.frame_budget_ms;
  options.session.quality.still_delay = std::chrono::milliseconds(o.still_delay_ms);
  options.session.quality.tier_switching = o.adaptive_quality;
  options.session.prefetch_timepoints = o.prefetch_timepoints;
  return options;
}

// The data roots' catalog (none without --data-root): every dataset a client can open goes
// through its shared DatasetStore (one copy per file, LRU under --cache-mb).
core::Result<std::unique_ptr<session::DatasetCatalog>> open_catalog(const ServeOptions& options) {
  if (options.data_roots.empty()) return std::unique_ptr<session::DatasetCatalog>();
  session::CatalogOptions catalog;
  catalog.roots = options.data_roots;
  catalog.store.cache_bytes = options.cache_mb << 20;
  catalog.store.open.max_volume_bytes = options.max_volume_mb << 20;
  // The levels a streamed timepoint's open pass makes share the renderer's streamed-pyramid bound.
  catalog.store.open.streamed_levels_bytes = (options.brick_cache_mb << 20) / 2;
  // A gzip NRRD too large to hold is inflated once into a raw copy there, then streamed.
  if (options.state_dir) {
    catalog.store.open.inflate_cache_dir = std::filesystem::path(*options.state_dir) / "nrrd-cache";
    catalog.store.open.inflate_cache_max_bytes = static_cast<std::uint64_t>(options.nrrd_cache_mb) << 20;
  }
  return session::DatasetCatalog::create(std::move(catalog));
}

// The demo, or a dataset under a data root (resolved by the catalog: nothing outside a root),
// and clients only ever see the root-relative name.
core::Result<session::SessionDataset> open_served_dataset(const ServeOptions& options,
                                                          session::DatasetCatalog* catalog) {
  const auto start = std::chrono::steady_clock::now();
  session::SessionDataset served;
  if (options.dataset.empty() || catalog == nullptr) {
    core::DemoOptions demo;
    demo.dims = options.demo_size;
    served.dataset = core::make_demo_dataset(demo);
    served.name = "demo";
    auto timepoint = served.dataset->timepoint(0);
    if (!timepoint) return timepoint.error();
    served.timepoint = *timepoint;
  } else {
    auto opened = catalog->open(options.dataset);
    if (!opened) return core::make_error(opened.error().code, "--dataset: " + opened.error().message);
    served = std::move(*opened);
  }
  const auto& info = served.dataset->info();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  log(LogLevel::kInfo, "app", "dataset ready",
      {{"dataset", served.name},
       {"dims", std::to_string(info.dims.x) + "x" + std::to_string(info.dims.y) + "x" + std::to_string(info.dims.z)},
       {"channels", std::to_string(info.channel_count)},
       {"ms", std::to_string(static_cast<int>(ms))}});
  return served;
}

}  // namespace

int run_serve(Args args, std::ostream& out, std::ostream& err) {
  auto parsed = parse_serve_options(args);
  if (!parsed) {
    err << "fluocast serve: " << parsed.error().message << "\n";
    return 2;
  }
  const ServeOptions& options = *parsed;
  if (options.help) {
    print_serve_help(out);
    return 0;
  }
  auto catalog = open_catalog(options);
  if (!catalog) {
    err << "fluocast serve: --data-root: " << catalog.error().message << "\n";
    return 1;
  }
  auto dataset = open_served_dataset(options, catalog->get());
  if (!dataset) {
    err << "fluocast serve: " << dataset.error().message << "\n";
    return 1;
  }

  render::RenderThreadOptions render_options;
  render_options.egl_platform = options.egl_platform;
  render_options.gpu_budget_mb = options.gpu_budget_mb;
  render_options.host_brick_cache_mb = options.brick_cache_mb;
  render_options.log = [](std::string_view line) { log(LogLevel::kInfo, "render", line); };
  auto renderer = render::RenderThread::start(render_options);
  if (!renderer) {
    err << "fluocast serve: cannot start the renderer: " << renderer.error().message << "\n";
    return 1;
  }
  const auto& gpu = (*renderer)->gpu_info();
  log(LogLevel::kInfo, "app", "renderer ready",
      {{"egl_platform", gpu.platform}, {"gl_vendor", gpu.vendor}, {"gl_renderer", gpu.renderer}, {"gl_version", gpu.version}});

  auto encoders = stream::EncoderPool::start({.threads = options.encoder_threads, .queue_capacity = 32});
  if (!encoders) {
    err << "fluocast serve: cannot start the encoders: " << encoders.error().message << "\n";
    return 1;
  }

  std::unique_ptr<session::SessionStore> store;
  if (options.state_dir) {
    auto opened = session::SessionStore::open(*options.state_dir);
    if (!opened) {
      err << "fluocast serve: --state-dir: " << opened.error().message << "\n";
      return 1;
    }
    store = std::move(*opened);
  }
  std::unique_ptr<session::MaskStore> masks;
  if (options.state_dir) {
    auto opened = session::MaskStore::open(std::filesystem::path(*options.state_dir) / "masks");
    if (!opened) {
      err << "fluocast serve: --state-dir: " << opened.error().message << "\n";
      return 1;
    }
    masks = std::move(*opened);
  }

  boost::asio::io_context io(options.io_threads);
  session::SessionServices services;
  services.renderer = renderer->get();
  services.encoders = encoders->get();
  services.server_version = FLUOCAST_VERSION;
  services.store = store.get();
  services.catalog = catalog->get();
  services.masks = masks.get();
  // Web workbench: one-time downloads (stills, movies) and a small pool for CPU work off the
  // session strands. Declared after `io` (their tasks post into it) and destroyed before it.
  auto downloads = session::DownloadStore::create();
  if (!downloads) {
    err << "fluocast serve: " << downloads.error().message << "\n";
    return 1;
  }
  io::IoThreadPool workers(2, 256);
  services.downloads = downloads->get();
  services.workers = &workers;
  if (auto ffmpeg = stream::find_executable("ffmpeg")) services.ffmpeg = *ffmpeg;
  log(LogLevel::kInfo, "app", "movie export", {{"format", services.ffmpeg.empty() ? "zip of PNGs (no ffmpeg on PATH)" : "mp4 (ffmpeg)"}});
  auto registry = std::make_unique<session::SessionRegistry>(io.get_executor(), services, *dataset,
                                                             registry_options(options));
  registry->restore();

  net::ServerOptions server_options;
  server_options.bind_address = options.bind;
  server_options.port = options.port;
  std::error_code ec;
  if (std::filesystem::is_directory(options.web_root, ec)) {
    server_options.web_root = options.web_root;
  } else if (options.web_root_explicit) {
    err << "fluocast serve: --web-root is not a directory\n";
    return 2;
  } else {
    log(LogLevel::kWarning, "app", "web client not built; GET / explains how to build it");
  }
  server_options.health = {FLUOCAST_VERSION, gpu.platform, gpu.vendor, gpu.renderer};
  server_options.allowed_origins = options.allowed_origins;
  server_options.max_connections_per_address = static_cast<std::size_t>(options.max_connections_per_address);
  server_options.datasets = catalog->get();
  server_options.tls_cert = options.tls_cert;
  server_options.tls_key = options.tls_key;
  auto server = net::Server::start(io, std::move(server_options), *registry);
  if (!server) {
    err << "fluocast serve: " << server.error().message << "\n";
    return 1;
  }
  // Tests and scripts parse exactly this line.
  out << "fluocast listening on " << (*server)->url() << std::endl;

  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  boost::asio::steady_timer drain(io);
  signals.async_wait([&](const boost::system::error_code& signal_ec, int signal_number) {
    if (signal_ec) return;
    log(LogLevel::kInfo, "app", "shutting down", {{"signal", std::to_string(signal_number)}});
    (*server)->stop();
    registry->close_all();  // each session saves its scene and closes its clients on its strand
    drain.expires_after(std::chrono::milliseconds(200));
    drain.async_wait([&](const boost::system::error_code&) { io.stop(); });
  });

  std::vector<std::thread> threads;
  for (int i = 1; i < options.io_threads; ++i) threads.emplace_back([&io] { io.run(); });
  io.run();
  for (auto& thread : threads) thread.join();

  server->reset();
  renderer->reset();
  encoders->reset();
  registry.reset();
  store.reset();  // writes what is still queued
  catalog->reset();  // after the sessions: joins its readers, then frees the cache
  masks.reset();
  log(LogLevel::kInfo, "app", "stopped");
  return 0;
}

}  // namespace fluocast::app
