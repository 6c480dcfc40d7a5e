#include "app/serve_options.hpp"

#include <charconv>
#include <cmath>
#include <functional>
#include <string_view>

namespace fluocast::app {

namespace {

using Setter = std::function<core::Status(ServeOptions&, std::string_view)>;

struct OptionSpec {
  std::string_view name;
  std::string_view value_name;  // empty: a flag without value
  std::string_view default_text;
  std::string_view help;
  Setter set;
};

core::Error bad(std::string_view option, std::string_view expected) {
  return core::make_error(core::ErrorCode::kInvalidArgument,
                          std::string(option) + ": expected " + std::string(expected));
}

template <typename Int>
core::Result<Int> parse_int(std::string_view text, Int lo, Int hi) {
  Int value{};
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || value < lo || value > hi) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "");
  }
  return value;
}

core::Result<double> parse_double(std::string_view text, double lo, double hi) {
  double value = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(value) || value < lo || value > hi) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "");
  }
  return value;
}

core::Status existing_directory(std::string_view option, std::string_view text, std::filesystem::path& out) {
  std::error_code ec;
  if (text.empty() || !std::filesystem::is_directory(std::filesystem::path(text), ec)) {
    return bad(option, "an existing directory");
  }
  out = std::filesystem::path(text);
  return {};
}

const std::vector<OptionSpec>& option_table() {
  static const std::vector<OptionSpec> table = {
      {"--port", "N", "8080", "TCP port; 0 picks a free one (the actual URL is printed)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<int>(v, 0, 65535);
         if (!n) return bad("--port", "an integer in [0, 65535]");
         o.port = static_cast<std::uint16_t>(*n);
         return {};
       }},
      {"--bind", "ADDRESS", "127.0.0.1", "IP address to listen on (0.0.0.0 for every interface)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         if (v.empty() || v.find_first_not_of("0123456789abcdefABCDEF.:") != std::string_view::npos) {
           return bad("--bind", "an IPv4 or IPv6 address");
         }
         o.bind = std::string(v);
         return {};
       }},
      {"--demo", "", "off", "serve the built-in procedural demo dataset",
       [](ServeOptions& o, std::string_view) -> core::Status {
         o.demo = true;
         return {};
       }},
      {"--demo-size", "XxYxZ", "256x256x64", "voxel dimensions of the demo dataset (each 8..1024)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         glm::ivec3 dims{0};
         std::string_view rest = v;
         for (int axis = 0; axis < 3; ++axis) {
           const auto x = rest.find('x');
           const std::string_view part = axis < 2 ? rest.substr(0, x) : rest;
           if (axis < 2 && x == std::string_view::npos) return bad("--demo-size", "XxYxZ, e.g. 64x64x16");
           auto n = parse_int<int>(part, 8, 1024);
           if (!n) return bad("--demo-size", "XxYxZ with each size in [8, 1024]");
           dims[axis] = *n;
           if (axis < 2) rest = rest.substr(x + 1);
         }
         o.demo_size = dims;
         return {};
       }},
      {"--data-root", "DIR", "none", "directory datasets may be listed and opened from, nothing outside it (repeatable)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         std::filesystem::path dir;
         if (auto s = existing_directory("--data-root", v, dir); !s) return s;
         if (o.data_roots.size() >= 64) return bad("--data-root", "at most 64 roots");
         o.data_roots.push_back(dir);
         return {};
       }},
      {"--cache-mb", "MB", "2048", "host memory for decoded timepoints, shared by all sessions (LRU; 16..1048576)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<std::size_t>(v, 16, 1048576);
         if (!n) return bad("--cache-mb", "an integer in [16, 1048576]");
         o.cache_mb = *n;
         return {};
       }},
      {"--max-volume-mb", "MB", "8192", "largest single timepoint a file may declare (1..1048576)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<std::size_t>(v, 1, 1048576);
         if (!n) return bad("--max-volume-mb", "an integer in [1, 1048576]");
         o.max_volume_mb = *n;
         return {};
       }},
      {"--prefetch", "N", "4", "timepoints read ahead during playback (0..64; 0 = none)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<int>(v, 0, 64);
         if (!n) return bad("--prefetch", "an integer in [0, 64]");
         o.prefetch_timepoints = *n;
         return {};
       }},
      {"--dataset", "PATH", "demo", "dataset new sessions start with, relative to a --data-root",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         if (v.empty()) return bad("--dataset", "a path relative to --data-root");
         o.dataset = std::string(v);
         return {};
       }},
      {"--web-root", "DIR", "<source>/web-client/dist", "directory of the built web client",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         if (auto s = existing_directory("--web-root", v, o.web_root); !s) return s;
         o.web_root_explicit = true;
         return {};
       }},
      {"--state-dir", "DIR", "none", "save sessions here (atomically) and restore them at start",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         if (v.empty()) return bad("--state-dir", "a directory path");
         o.state_dir = std::filesystem::path(v);
         return {};
       }},
      {"--tls-cert", "FILE", "none", "PEM certificate chain: serve HTTPS/wss directly (with --tls-key)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         if (v.empty()) return bad("--tls-cert", "a PEM file path");
         o.tls_cert = std::filesystem::path(v);
         return {};
       }},
      {"--tls-key", "FILE", "none", "PEM private key of --tls-cert",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         if (v.empty()) return bad("--tls-key", "a PEM file path");
         o.tls_key = std::filesystem::path(v);
         return {};
       }},
      {"--threads", "N", "2", "network threads (1..64)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<int>(v, 1, 64);
         if (!n) return bad("--threads", "an integer in [1, 64]");
         o.io_threads = *n;
         return {};
       }},
      {"--encoder-threads", "N", "2", "JPEG encoder threads (1..64)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<int>(v, 1, 64);
         if (!n) return bad("--encoder-threads", "an integer in [1, 64]");
         o.encoder_threads = *n;
         return {};
       }},
      {"--frame-budget-ms", "MS", "33", "interactive frame-time budget that picks the resolution scale",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_double(v, 1.0, 10000.0);
         if (!n) return bad("--frame-budget-ms", "a number in [1, 10000]");
         o.frame_budget_ms = *n;
         return {};
       }},
      {"--gpu-budget-mb", "MB", "0 (no budget)", "GPU memory for volume data; larger volumes are drawn as bricks in an LRU",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<int>(v, 0, 1 << 20);
         if (!n) return bad("--gpu-budget-mb", "an integer in [0, 1048576]");
         o.gpu_budget_mb = static_cast<std::size_t>(*n);
         return {};
       }},
      {"--brick-cache-mb", "MB", "256",
       "host memory for bricks of timepoints streamed from disk (those larger than --cache-mb; 1..1048576)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<std::size_t>(v, 1, 1048576);
         if (!n) return bad("--brick-cache-mb", "an integer in [1, 1048576]");
         o.brick_cache_mb = *n;
         return {};
       }},
      {"--nrrd-cache-mb", "MB", "65536",
       "disk for raw copies of gzip NRRD files streamed from disk (<--state-dir>/nrrd-cache, all files "
       "together; least recently used copies no open dataset holds make room; 1..1073741824)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<std::size_t>(v, 1, std::size_t{1} << 30);
         if (!n) return bad("--nrrd-cache-mb", "an integer in [1, 1073741824]");
         o.nrrd_cache_mb = *n;
         return {};
       }},
      {"--still-delay-ms", "MS", "150", "idle time after the last input before the still frame",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<int>(v, 0, 60000);
         if (!n) return bad("--still-delay-ms", "an integer in [0, 60000]");
         o.still_delay_ms = *n;
         return {};
       }},
      {"--no-adaptive", "", "off", "render every frame at full quality (no interactive tier)",
       [](ServeOptions& o, std::string_view) -> core::Status {
         o.adaptive_quality = false;
         return {};
       }},
      {"--max-sessions", "N", "256", "sessions kept at once",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<int>(v, 1, 100000);
         if (!n) return bad("--max-sessions", "an integer in [1, 100000]");
         o.max_sessions = *n;
         return {};
       }},
      {"--max-clients", "N", "64", "clients per session",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<int>(v, 1, 10000);
         if (!n) return bad("--max-clients", "an integer in [1, 10000]");
         o.max_clients_per_session = *n;
         return {};
       }},
      {"--max-connections-per-address", "N", "64",
       "open connections from one address (raise it behind a reverse proxy: all clients share its address)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         auto n = parse_int<int>(v, 1, 100000);
         if (!n) return bad("--max-connections-per-address", "an integer in [1, 100000]");
         o.max_connections_per_address = *n;
         return {};
       }},
      {"--allow-origin", "ORIGIN", "same host", "allowed WebSocket Origin, e.g. https://viewer.lab (repeatable)",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         if (v.find("://") == std::string_view::npos) return bad("--allow-origin", "scheme://host[:port]");
         o.allowed_origins.emplace_back(v);
         return {};
       }},
      {"--egl-platform", "NAME", "auto", "force the EGL platform: device or surfaceless",
       [](ServeOptions& o, std::string_view v) -> core::Status {
         if (v != "device" && v != "surfaceless" && v != "auto") return bad("--egl-platform", "device, surfaceless or auto");
         o.egl_platform = v == "auto" ? "" : std::string(v);
         return {};
       }},
      {"--help", "", "", "show this help",
       [](ServeOptions& o, std::string_view) -> core::Status {
         o.help = true;
         return {};
       }},
  };
  return table;
}

}  // namespace

std::filesystem::path default_web_root() { return std::filesystem::path(FLUOCAST_DEFAULT_WEB_ROOT); }

core::Result<ServeOptions> parse_serve_options(Args args) {
  ServeOptions options;
  options.web_root = default_web_root();
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string_view arg = args[i];
    std::string_view name = arg;
    std::optional<std::string_view> inline_value;
    if (const auto eq = arg.find('='); arg.starts_with("--") && eq != std::string_view::npos) {
      name = arg.substr(0, eq);
      inline_value = arg.substr(eq + 1);
    }
    if (name == "-h") name = "--help";
    const OptionSpec* spec = nullptr;
    for (const auto& candidate : option_table()) {
      if (candidate.name == name) spec = &candidate;
    }
    if (spec == nullptr) {
      return core::make_error(core::ErrorCode::kInvalidArgument,
                              "unknown option '" + std::string(arg) + "' (see fluocast serve --help)");
    }
    std::string_view value;
    if (!spec->value_name.empty()) {
      if (inline_value) {
        value = *inline_value;
      } else if (i + 1 < args.size()) {
        value = args[++i];
      } else {
        return core::make_error(core::ErrorCode::kInvalidArgument,
                                std::string(name) + " needs a value (" + std::string(spec->value_name) + ")");
      }
    } else if (inline_value) {
      return core::make_error(core::ErrorCode::kInvalidArgument, std::string(name) + " takes no value");
    }
    if (auto status = spec->set(options, value); !status) return status.error();
  }
  if (options.demo && !options.dataset.empty()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "--demo and --dataset exclude each other");
  }
  if (options.tls_cert.has_value() != options.tls_key.has_value()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "--tls-cert and --tls-key go together");
  }
  if (!options.dataset.empty() && options.data_roots.empty()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "--dataset needs --data-root");
  }
  if (!options.help && !options.demo && options.dataset.empty() && options.data_roots.empty()) {
    return core::make_error(core::ErrorCode::kInvalidArgument,
                            "nothing to show: pass --demo, or --data-root DIR [--dataset PATH]");
  }
  return options;
}

void print_serve_help(std::ostream& out) {
  out << "usage: fluocast serve [options]\n"
         "Starts the render server: HTTP + WebSocket on one port, frames rendered offscreen (EGL).\n\n"
         "options:\n";
  print_serve_options(out);
}

void print_serve_options(std::ostream& out) {
  for (const auto& spec : option_table()) {
    std::string left = "  " + std::string(spec.name);
    if (!spec.value_name.empty()) left += " " + std::string(spec.value_name);
    if (left.size() < 28) left.resize(28, ' ');
    else left += "  ";
    out << left << spec.help;
    if (spec.name == "--web-root") {
      out << " (default: " << default_web_root().string() << ")";
    } else if (!spec.default_text.empty()) {
      out << " (default: " << spec.default_text << ")";
    }
    out << "\n";
  }
}

}  // namespace fluocast::app
