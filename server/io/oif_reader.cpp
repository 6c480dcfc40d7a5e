// Olympus FluoView: OIF (UTF-16 ini + "NAME.oif.files/" folder of one TIFF per plane) and OIB
// (the same files packed into an OLE2 compound file, mapped by OibInfo.txt). A timepoint over
// OpenOptions::stream_above_bytes is streamed plane by plane like any TIFF layout.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <tuple>

#include "io/ini_file.hpp"
#include "io/ole_file.hpp"
#include "io/plane_source.hpp"
#include "io/reader.hpp"
#include "io/text_utils.hpp"

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

struct Axis {
  long long size = 0;
  std::optional<double> start, end, interval;
  std::string unit;
};

struct PlaneName { int c = 0, z = 0, t = 0; };

// "s_C001Z002T003.tif" (Z and T optional, any prefix before "C") -> zero-based (c, z, t).
std::optional<PlaneName> parse_plane_name(std::string_view name) {
  const std::string lower = to_lower(name);
  if (lower.size() < 5 || lower.substr(lower.size() - 4) != ".tif") return std::nullopt;
  const std::string_view stem = std::string_view(lower).substr(0, lower.size() - 4);
  const auto under = stem.rfind('_');
  std::string_view rest = under == std::string_view::npos ? stem : stem.substr(under + 1);
  PlaneName p;
  bool have_c = false;
  while (!rest.empty()) {
    const char axis = rest.front();
    rest.remove_prefix(1);
    std::size_t n = 0;
    while (n < rest.size() && std::isdigit(static_cast<unsigned char>(rest[n]))) ++n;
    if (n == 0 || n > 6) return std::nullopt;
    const int value = static_cast<int>(*parse_integer(rest.substr(0, n))) - 1;
    rest.remove_prefix(n);
    if (value < 0) return std::nullopt;
    if (axis == 'c') { p.c = value; have_c = true; }
    else if (axis == 'z') p.z = value;
    else if (axis == 't') p.t = value;
    else return std::nullopt;  // lambda (L) or other axes are not read
  }
  if (!have_c) return std::nullopt;
  return p;
}

std::optional<double> unit_um(const std::string& unit) { return micrometres_per_unit(unit); }

// Builds the dataset from the main ini and the available plane TIFFs (name -> input).
core::Result<ReaderOutput> build_olympus(const std::string& name, const char* format, const IniFile& ini,
                                         const std::map<std::string, TiffInput>& tiffs, const OpenOptions& options) {
  std::map<char, Axis> axes;
  for (int i = 0; i < 16; ++i) {
    const std::string section = "Axis " + std::to_string(i) + " Parameters Common";
    auto code = ini.get(section, "AxisCode");
    if (!code || code->size() != 1) continue;
    Axis axis;
    if (auto v = ini.get(section, "MaxSize")) axis.size = parse_integer(*v).value_or(-1);
    axis.start = ini.get_double(section, "StartPosition");
    axis.end = ini.get_double(section, "EndPosition");
    axis.interval = ini.get_double(section, "Interval");
    axis.unit = ini.get(section, "UnitName").value_or(ini.get(section, "PixUnit").value_or(""));
    axes[(*code)[0]] = axis;
  }
  const auto size = [&](char code) { auto it = axes.find(code); return it == axes.end() ? 0LL : it->second.size; };
  const long long X = size('X'), Y = size('Y');
  const long long C = std::max(size('C'), 1LL), Z = std::max(size('Z'), 1LL), T = std::max(size('T'), 1LL);
  if (X <= 0 || Y <= 0 || size('C') < 0 || size('Z') < 0 || size('T') < 0) {
    return core::make_error(core::ErrorCode::kCorruptData, name + ": axis sizes are missing or invalid");
  }
  if (C > options.max_channels || T > options.max_timepoints || Z > (1 << 20)) {
    return core::make_error(core::ErrorCode::kResourceExhausted, name + ": declared axis sizes exceed the limits");
  }

  // Map planes to files and check that every plane exists.
  std::map<std::tuple<int, int, int>, const TiffInput*> planes;
  for (const auto& [file, input] : tiffs) {
    if (auto p = parse_plane_name(file)) planes[{p->c, p->z, p->t}] = &input;
  }
  TiffLayout layout;
  std::map<const TiffInput*, int> index;
  for (long long t = 0; t < T; ++t) {
    for (long long c = 0; c < C; ++c) {
      for (long long z = 0; z < Z; ++z) {
        const auto it = planes.find({static_cast<int>(c), static_cast<int>(z), static_cast<int>(t)});
        if (it == planes.end()) {
          char buffer[64];
          std::snprintf(buffer, sizeof buffer, "C%03lldZ%03lldT%03lld", c + 1, z + 1, t + 1);
          return core::make_error(core::ErrorCode::kCorruptData, name + ": the plane file for " + buffer + " is missing");
        }
        auto [slot, added] = index.emplace(it->second, static_cast<int>(layout.files.size()));
        if (added) layout.files.push_back(*it->second);
        layout.planes.push_back({slot->second, 0, 0, 0});
      }
    }
  }
  // The first plane fixes the type; the reader checks every other plane against it.
  auto first = TiffFile::open(layout.files.front(), options.max_volume_bytes);
  if (!first) return first.error();
  auto page = first->page();
  if (!page) return page.error();
  auto type = page->data_type();
  if (!type) return first->error(type.error().code, type.error().message);
  if (page->width != X || page->height != Y || page->samples != 1) {
    return first->error(core::ErrorCode::kCorruptData, "plane is " + std::to_string(page->width) + "x" +
                                                           std::to_string(page->height) + " but the settings say " +
                                                           std::to_string(X) + "x" + std::to_string(Y));
  }
  // A timepoint over the streaming bound (issue #9 p3) is streamed plane by plane (one TIFF per
  // plane, on disk or in the compound file), never allocated whole: no allocation limit for it.
  const bool streamed = options.stream_above_bytes > 0 &&
                        static_cast<double>(X) * static_cast<double>(Y) * static_cast<double>(Z) * static_cast<double>(C) *
                                static_cast<double>(core::bytes_per_voxel(type.value())) >
                            static_cast<double>(options.stream_above_bytes);
  auto bytes = core::checked_volume_bytes({X, Y, Z}, C, type.value(),
                                          streamed ? std::numeric_limits<std::size_t>::max() : options.max_volume_bytes);
  if (!bytes) return core::make_error(bytes.error().code, name + ": " + bytes.error().message);

  core::DatasetInfo info;
  info.name = name;
  info.format = format;
  info.dims = {static_cast<int>(X), static_cast<int>(Y), static_cast<int>(Z)};
  info.channel_count = static_cast<int>(C);
  info.timepoint_count = static_cast<int>(T);
  info.type = type.value();

  // Pixel size: the reference image's convert values, else the axis range over its pixels.
  const auto axis_step_um = [&](char code) -> std::optional<double> {
    auto it = axes.find(code);
    if (it == axes.end()) return std::nullopt;
    const Axis& a = it->second;
    auto factor = unit_um(a.unit);
    if (!factor) return std::nullopt;
    if (code != 'X' && code != 'Y' && a.interval && *a.interval > 0.0) return *a.interval * *factor;
    if (a.start && a.end && a.size > 1) return std::abs(*a.end - *a.start) / static_cast<double>(a.size - 1) * *factor;
    return std::nullopt;
  };
  const auto convert_um = [&](const char* value_key, const char* unit_key, char code) -> std::optional<double> {
    auto v = ini.get_double("Reference Image Parameter", value_key);
    auto factor = unit_um(ini.get("Reference Image Parameter", unit_key).value_or("um"));
    if (v && factor && *v > 0.0) return *v * *factor;
    return axis_step_um(code);
  };
  set_voxel_size(info, convert_um("WidthConvertValue", "WidthUnit", 'X'), convert_um("HeightConvertValue", "HeightUnit", 'Y'),
                 Z > 1 ? axis_step_um('Z') : std::nullopt);
  if (auto it = axes.find('T'); it != axes.end() && it->second.interval && *it->second.interval > 0.0) {
    const std::string unit = to_lower(it->second.unit);
    const double factor = unit == "ms" ? 1e-3 : unit == "us" ? 1e-6 : unit == "min" ? 60.0 : 1.0;
    info.time_interval_s = *it->second.interval * factor;
  }
  info.channels.resize(static_cast<std::size_t>(C));
  for (long long c = 0; c < C; ++c) {
    const std::string section = "Channel " + std::to_string(c + 1) + " Parameters";
    core::ChannelInfo& ch = info.channels[static_cast<std::size_t>(c)];
    ch.name = ini.get(section, "CH Name").value_or("");
    if (ch.name.empty()) ch.name = ini.get(section, "DyeName").value_or("");
    if (auto ex = ini.get_double(section, "ExcitationWavelength"); ex && *ex > 0.0) ch.excitation_nm = *ex;
    if (auto em = ini.get_double(section, "EmissionWavelength"); em && *em > 0.0) ch.emission_nm = *em;
  }
  finish_channels(info);
  std::optional<int> declared;
  if (auto bits = ini.get_double("Reference Image Parameter", "ValidBitCounts"); bits && *bits >= 1 && *bits <= 16) {
    declared = static_cast<int>(*bits);
  }
  ReaderOutput out;
  out.declared_bits = declared;
  out.source = std::make_unique<TiffPlaneSource>(info, std::move(layout), options.max_volume_bytes, options.buffers,
                                                 options.stream_above_bytes, options.streamed_levels_bytes);
  out.info = std::move(info);
  return out;
}

}  // namespace

core::Result<ReaderOutput> read_oif(const fs::path& path, const OpenOptions& options) {
  const std::string name = path.filename().string();
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::make_error(core::ErrorCode::kNotFound, name + ": cannot be opened");
  const std::string raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::span<const std::byte> text(reinterpret_cast<const std::byte*>(raw.data()), raw.size());
  auto ini = IniFile::parse(text);
  if (!ini) return core::make_error(ini.error().code, name + ": " + ini.error().message);
  fs::path folder = path;
  folder += ".files";
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    return core::make_error(core::ErrorCode::kNotFound, name + ": its folder " + folder.filename().string() + " is missing");
  }
  std::map<std::string, TiffInput> tiffs;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    const std::string file = entry.path().filename().string();
    tiffs[file] = TiffInput{entry.path(), {}, folder.filename().string() + "/" + file};
  }
  if (ec) return core::make_error(core::ErrorCode::kIo, name + ": its folder cannot be listed");
  return build_olympus(name, "oif", ini.value(), tiffs, options);
}

core::Result<ReaderOutput> read_oib(const fs::path& path, const OpenOptions& options) {
  const std::string name = path.filename().string();
  auto opened = OleFile::open(path, options.max_volume_bytes);
  if (!opened) return opened.error();
  auto ole = std::make_shared<const OleFile>(std::move(opened).value());
  auto info_text = ole->read_stream("OibInfo.txt");
  if (!info_text) return core::make_error(core::ErrorCode::kCorruptData, name + ": not an OIB file (no OibInfo.txt)");
  auto oib_info = IniFile::parse(*info_text.value());
  if (!oib_info) return core::make_error(core::ErrorCode::kCorruptData, name + ": OibInfo.txt is unreadable");
  auto main_stream = oib_info->get("OibSaveInfo", "MainFileName");
  if (!main_stream) return core::make_error(core::ErrorCode::kCorruptData, name + ": OibInfo.txt names no main file");
  // Each "StreamNNNNN=Storage00001/s_C001.tif" lives at "Storage00001/StreamNNNNN".
  std::map<std::string, TiffInput> tiffs;
  for (const auto& entry : ole->streams()) {
    const std::string& stream = entry.first;
    const auto slash = stream.rfind('/');
    const std::string key = slash == std::string::npos ? stream : stream.substr(slash + 1);
    auto original = oib_info->get("OibSaveInfo", key);
    if (!original) continue;
    const auto oslash = original->rfind('/');
    const std::string file = oslash == std::string::npos ? *original : original->substr(oslash + 1);
    const std::string stream_path = stream;
    tiffs[file] = TiffInput{{}, [ole, stream_path]() { return ole->read_stream(stream_path); }, name + ":" + file};
  }
  auto main = ole->read_stream(*main_stream);
  if (!main) return main.error();
  auto ini = IniFile::parse(*main.value());
  if (!ini) return core::make_error(ini.error().code, name + ": the main settings stream is unreadable");
  return build_olympus(name, "oib", ini.value(), tiffs, options);
}

}  // namespace fluocast::io
