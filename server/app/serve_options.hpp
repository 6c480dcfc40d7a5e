#pragma once
// `fluocast serve` options: one table drives parsing, validation and --help (every option with
// its default), so the help text cannot drift from what the parser accepts.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "app/commands.hpp"
#include "core/result.hpp"

namespace fluocast::app {

struct ServeOptions {
  std::uint16_t port = 8080;
  std::string bind = "127.0.0.1";
  bool demo = false;
  glm::ivec3 demo_size{256, 256, 64};
  std::vector<std::filesystem::path> data_roots;  // --data-root, repeatable
  std::string dataset;  // path relative to a data root (default: the demo)
  std::size_t cache_mb = 2048;         // host LRU of decoded timepoints
  std::size_t max_volume_mb = 8192;    // largest single timepoint a reader may allocate
  int prefetch_timepoints = 4;         // read ahead of playback
  std::optional<std::filesystem::path> state_dir;  // persistence; created when missing
  std::optional<std::filesystem::path> tls_cert;   // direct TLS (with tls_key); nginx in front is preferred
  std::optional<std::filesystem::path> tls_key;
  std::filesystem::path web_root;  // default: the source tree's web-client/dist
  bool web_root_explicit = false;  // a missing explicit --web-root is an error; the default only warns
  int io_threads = 2;
  int encoder_threads = 2;
  double frame_budget_ms = 33.0;
  int still_delay_ms = 150;
  bool adaptive_quality = true;
  int max_sessions = 256;
  int max_clients_per_session = 64;
  int max_connections_per_address = 64;
  std::vector<std::string> allowed_origins;
  std::string egl_platform;  // "" automatic
  std::size_t gpu_budget_mb = 0;  // 0 = no budget (issue #9: bricking above it)
  // Host memory for bricks of timepoints streamed from disk (larger than half of cache_mb).
  std::size_t brick_cache_mb = 256;
  // Disk for the raw copies of streamed gzip NRRD files in <state_dir>/nrrd-cache, all together.
  std::size_t nrrd_cache_mb = 65536;
  bool help = false;
};

std::filesystem::path default_web_root();

// Parses `fluocast serve` arguments. Errors name the option and the accepted values.
core::Result<ServeOptions> parse_serve_options(Args args);

void print_serve_help(std::ostream& out);
// The option table alone (one line per option with its default), shared with `fluocast --help`.
void print_serve_options(std::ostream& out);

}  // namespace fluocast::app
