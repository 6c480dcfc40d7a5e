// `fluocast info PATH [--json] [--max-volume-mb N]`: what a dataset holds, read the way the
// server reads it (metadata of every timepoint, data of the first for the true maximum).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <ostream>
#include <sstream>
#include <cstdlib>
#include <string>
#include <vector>

#include "app/commands.hpp"
#include "core/dataset.hpp"
#include "io/open_dataset.hpp"
#include "core/json_text.hpp"

namespace fluocast::app {

namespace {


std::string number(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << std::setprecision(12) << v;
  return s.str();
}

std::string optional_number(const std::optional<double>& v) { return v ? number(*v) : "null"; }

std::string hex_color(const glm::vec3& c) {
  char buffer[8];
  const auto byte = [](float v) { return static_cast<int>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); };
  std::snprintf(buffer, sizeof buffer, "#%02x%02x%02x", byte(c.r), byte(c.g), byte(c.b));
  return buffer;
}

void print_json(const core::DatasetInfo& info, const std::vector<glm::ivec3>& levels, std::ostream& out) {
  out << "{\n";
  out << "  \"name\": " << core::json_quote(info.name) << ",\n";
  out << "  \"format\": " << core::json_quote(info.format) << ",\n";
  out << "  \"dims\": {\"x\": " << info.dims.x << ", \"y\": " << info.dims.y << ", \"z\": " << info.dims.z
      << ", \"c\": " << info.channel_count << ", \"t\": " << info.timepoint_count << "},\n";
  out << "  \"dtype\": " << core::json_quote(core::data_type_name(info.type)) << ",\n";
  out << "  \"significant_bits\": " << info.significant_bits << ",\n";
  out << "  \"voxel_size_um\": {\"x\": " << number(info.voxel_size_um.x) << ", \"y\": " << number(info.voxel_size_um.y)
      << ", \"z\": " << number(info.voxel_size_um.z) << ", \"from_file\": " << (info.voxel_size_from_file ? "true" : "false")
      << "},\n";
  out << "  \"channels\": [";
  for (std::size_t i = 0; i < info.channels.size(); ++i) {
    const core::ChannelInfo& ch = info.channels[i];
    out << (i ? ",\n    " : "\n    ") << "{\"name\": " << core::json_quote(ch.name)
        << ", \"excitation_nm\": " << optional_number(ch.excitation_nm)
        << ", \"emission_nm\": " << optional_number(ch.emission_nm) << ", \"color\": " << core::json_quote(hex_color(ch.color))
        << "}";
  }
  out << (info.channels.empty() ? "],\n" : "\n  ],\n");
  out << "  \"timepoints\": " << info.timepoint_count << ",\n";
  out << "  \"time_interval_s\": " << (info.time_interval_s > 0.0 ? number(info.time_interval_s) : "null") << ",\n";
  out << "  \"resolution_levels\": [";
  for (std::size_t i = 0; i < levels.size(); ++i) {
    out << (i ? ", " : "") << "{\"x\": " << levels[i].x << ", \"y\": " << levels[i].y << ", \"z\": " << levels[i].z << "}";
  }
  out << "],\n";
  out << "  \"bytes_per_timepoint\": " << info.bytes_per_timepoint() << ",\n";
  out << "  \"bytes\": " << info.total_bytes() << "\n";
  out << "}\n";
}

void print_text(const core::DatasetInfo& info, const std::vector<glm::ivec3>& levels, std::ostream& out) {
  out << "name:             " << info.name << "\n";
  out << "format:           " << info.format << "\n";
  out << "dims (x,y,z,c,t): " << info.dims.x << " x " << info.dims.y << " x " << info.dims.z << ", "
      << info.channel_count << " channel(s), " << info.timepoint_count << " timepoint(s)\n";
  out << "dtype:            " << core::data_type_name(info.type) << " (" << info.significant_bits
      << " significant bits)\n";
  out << "voxel size (um):  " << number(info.voxel_size_um.x) << " x " << number(info.voxel_size_um.y) << " x "
      << number(info.voxel_size_um.z) << (info.voxel_size_from_file ? " (from file)" : " (defaulted: not in file)")
      << "\n";
  if (info.time_interval_s > 0.0) out << "time interval:    " << number(info.time_interval_s) << " s\n";
  for (std::size_t i = 0; i < info.channels.size(); ++i) {
    const core::ChannelInfo& ch = info.channels[i];
    out << "channel " << i << ":        " << ch.name;
    if (ch.excitation_nm) out << ", excitation " << number(*ch.excitation_nm) << " nm";
    if (ch.emission_nm) out << ", emission " << number(*ch.emission_nm) << " nm";
    out << ", color " << hex_color(ch.color) << "\n";
  }
  if (!levels.empty()) {
    out << "levels in file:   ";
    for (std::size_t i = 0; i < levels.size(); ++i) {
      out << (i ? ", " : "") << levels[i].x << " x " << levels[i].y << " x " << levels[i].z;
    }
    out << "\n";
  }
  out << "bytes:            " << info.total_bytes() << " (" << info.bytes_per_timepoint() << " per timepoint)\n";
}

}  // namespace

int run_info(Args args, std::ostream& out, std::ostream& err) {
  std::string path;
  bool json = false;
  io::OpenOptions options;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string_view a = args[i];
    if (a == "--json") {
      json = true;
    } else if (a == "--max-volume-mb" && i + 1 < args.size()) {
      const std::string value(args[++i]);
      char* end = nullptr;
      const unsigned long long mb = std::strtoull(value.c_str(), &end, 10);
      if (value.empty() || *end != '\0' || mb == 0 || mb > (1ull << 24)) {
        err << "fluocast info: --max-volume-mb needs a positive number of MiB\n";
        return 2;
      }
      options.max_volume_bytes = static_cast<std::size_t>(mb) << 20;
    } else if (a == "--series" && i + 1 < args.size()) {
      const std::string value(args[++i]);
      char* end = nullptr;
      const long series = std::strtol(value.c_str(), &end, 10);
      if (value.empty() || *end != '\0' || series < 0 || series > 100000) {
        err << "fluocast info: --series needs a non-negative index\n";
        return 2;
      }
      options.series = static_cast<int>(series);
    } else if (a == "-h" || a == "--help") {
      out << "usage: fluocast info PATH [--json] [--max-volume-mb N] [--series I]\n";
      return 0;
    } else if (!a.empty() && a.front() == '-') {
      err << "fluocast info: unknown option " << a << "\n";
      return 2;
    } else if (path.empty()) {
      path = std::string(a);
    } else {
      err << "fluocast info: only one PATH may be given\n";
      return 2;
    }
  }
  if (path.empty()) {
    err << "usage: fluocast info PATH [--json] [--max-volume-mb N] [--series I]\n";
    return 2;
  }
  auto dataset = io::open_dataset(path, options);
  if (!dataset) {
    err << "fluocast info: " << dataset.error().message << "\n";
    return 1;
  }
  // The file's coarser resolutions (OME-Zarr multiscales, OME-TIFF SubIFDs) come with each
  // timepoint; the first one was read on open.
  auto first = dataset.value()->timepoint(0);
  if (!first) {
    err << "fluocast info: " << first.error().message << "\n";
    return 1;
  }
  std::vector<glm::ivec3> levels;
  for (const auto& level : first.value()->levels) {
    if (!level.empty() && level.front()) levels.push_back(level.front()->dims());
  }
  if (json) {
    print_json(dataset.value()->info(), levels, out);
  } else {
    print_text(dataset.value()->info(), levels, out);
  }
  return 0;
}

}  // namespace fluocast::app
