#include "io/zarr_metadata.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <boost/json.hpp>

#include "io/text_utils.hpp"

namespace fluocast::io {

namespace json = boost::json;

namespace {

constexpr int kMaxRank = 8;
constexpr int kMaxLevels = 32;

core::Error corrupt(const std::string& message) { return core::make_error(core::ErrorCode::kCorruptData, message); }
core::Error unsupported(const std::string& message) {
  return core::make_error(core::ErrorCode::kUnsupported, message);
}

core::Result<json::object> parse_object(std::string_view text, const char* what) {
  boost::system::error_code ec;
  json::value value = json::parse(json::string_view(text.data(), text.size()), ec);
  if (ec) return corrupt(std::string(what) + " is not valid JSON (" + ec.message() + ")");
  if (!value.is_object()) return corrupt(std::string(what) + " is not a JSON object");
  return std::move(value.as_object());
}

std::optional<double> as_number(const json::value& v) {
  if (v.is_int64()) return static_cast<double>(v.as_int64());
  if (v.is_uint64()) return static_cast<double>(v.as_uint64());
  if (v.is_double()) return v.as_double();
  return std::nullopt;
}

std::optional<std::string_view> as_text(const json::value* v) {
  if (v == nullptr || !v->is_string()) return std::nullopt;
  const json::string& s = v->as_string();
  return std::string_view(s.data(), s.size());
}

core::Result<std::vector<std::int64_t>> positive_integers(const json::object& o, const char* key) {
  const json::value* v = o.if_contains(key);
  if (v == nullptr || !v->is_array()) return corrupt(std::string(".zarray: \"") + key + "\" must be an array of integers");
  std::vector<std::int64_t> out;
  for (const json::value& item : v->as_array()) {
    std::int64_t n = 0;
    if (item.is_int64()) {
      n = item.as_int64();
    } else if (item.is_uint64() && item.as_uint64() <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
      n = static_cast<std::int64_t>(item.as_uint64());
    } else {
      return corrupt(std::string(".zarray: \"") + key + "\" must hold integers");
    }
    if (n <= 0 || n > (std::int64_t{1} << 40)) {
      return corrupt(std::string(".zarray: \"") + key + "\" holds " + std::to_string(n) + " (must be positive)");
    }
    out.push_back(n);
  }
  if (out.empty() || out.size() > kMaxRank) {
    return corrupt(std::string(".zarray: \"") + key + "\" must have 1.." + std::to_string(kMaxRank) + " entries");
  }
  return out;
}

core::Status parse_dtype(std::string_view dtype, ZarrArrayMeta& meta) {
  if (dtype.size() != 3) return unsupported(".zarray: dtype \"" + std::string(dtype) + "\" is not supported (u1, u2, f4)");
  const char order = dtype[0];
  const std::string_view kind = dtype.substr(1);
  if (order != '<' && order != '>' && order != '|') return corrupt(".zarray: dtype \"" + std::string(dtype) + "\" has no byte order");
  if (kind == "u1" || kind == "b1") {
    meta.type = core::DataType::kU8;
  } else if (kind == "u2") {
    meta.type = core::DataType::kU16;
  } else if (kind == "f4") {
    meta.type = core::DataType::kF32;
  } else {
    return unsupported(".zarray: dtype \"" + std::string(dtype) +
                       "\" is not supported (unsigned 8/16-bit and 32-bit float only)");
  }
  meta.big_endian = order == '>' && meta.type != core::DataType::kU8;
  return {};
}

core::Status parse_compressor(const json::value* v, ZarrArrayMeta& meta) {
  if (v == nullptr || v->is_null()) {
    meta.compressor = ZarrCompressor::kRaw;
    return {};
  }
  if (!v->is_object()) return corrupt(".zarray: \"compressor\" must be null or an object");
  const auto id = as_text(v->as_object().if_contains("id"));
  if (!id) return corrupt(".zarray: the compressor has no \"id\"");
  if (*id == "blosc") {
    meta.compressor = ZarrCompressor::kBlosc;
  } else if (*id == "zstd") {
    meta.compressor = ZarrCompressor::kZstd;
  } else if (*id == "gzip") {
    meta.compressor = ZarrCompressor::kGzip;
  } else if (*id == "zlib") {
    meta.compressor = ZarrCompressor::kZlib;
  } else {
    return unsupported(".zarray: compressor \"" + std::string(*id) + "\" is not supported (blosc, zstd, gzip, zlib, none)");
  }
  return {};
}

core::Status parse_fill_value(const json::value* v, ZarrArrayMeta& meta) {
  if (v == nullptr || v->is_null()) {
    meta.fill_value = 0.0;
    return {};
  }
  if (auto n = as_number(*v)) {
    meta.fill_value = *n;
  } else if (v->is_bool()) {
    meta.fill_value = v->as_bool() ? 1.0 : 0.0;
  } else if (auto text = as_text(v); text && meta.type == core::DataType::kF32) {
    if (*text == "NaN") {
      meta.fill_value = std::numeric_limits<double>::quiet_NaN();
    } else if (*text == "Infinity") {
      meta.fill_value = std::numeric_limits<double>::infinity();
    } else if (*text == "-Infinity") {
      meta.fill_value = -std::numeric_limits<double>::infinity();
    } else {
      return corrupt(".zarray: fill_value \"" + std::string(*text) + "\" is not a number");
    }
    return {};
  } else {
    return corrupt(".zarray: fill_value must be a number or null");
  }
  if (meta.type != core::DataType::kF32) {
    const double top = meta.type == core::DataType::kU8 ? 255.0 : 65535.0;
    if (!(meta.fill_value >= 0.0 && meta.fill_value <= top) || meta.fill_value != std::floor(meta.fill_value)) {
      return corrupt(".zarray: fill_value does not fit the dtype");
    }
  }
  return {};
}

}  // namespace

const char* zarr_compressor_name(ZarrCompressor c) {
  switch (c) {
    case ZarrCompressor::kRaw: return "raw";
    case ZarrCompressor::kBlosc: return "blosc";
    case ZarrCompressor::kZstd: return "zstd";
    case ZarrCompressor::kGzip: return "gzip";
    case ZarrCompressor::kZlib: return "zlib";
  }
  return "raw";
}

std::uint64_t ZarrArrayMeta::chunk_elements() const {
  std::uint64_t n = 1;
  for (std::int64_t c : chunks) n *= static_cast<std::uint64_t>(c);
  return n;
}

core::Result<ZarrArrayMeta> parse_zarray(std::string_view text) {
  auto parsed = parse_object(text, ".zarray");
  if (!parsed) return parsed.error();
  const json::object& o = parsed.value();
  const json::value* format = o.if_contains("zarr_format");
  if (format == nullptr || !as_number(*format) || *as_number(*format) != 2.0) {
    return unsupported(".zarray: only zarr_format 2 is supported");
  }
  ZarrArrayMeta meta;
  auto shape = positive_integers(o, "shape");
  if (!shape) return shape.error();
  auto chunks = positive_integers(o, "chunks");
  if (!chunks) return chunks.error();
  meta.shape = std::move(shape.value());
  meta.chunks = std::move(chunks.value());
  if (meta.shape.size() != meta.chunks.size()) {
    return corrupt(".zarray: \"shape\" has " + std::to_string(meta.shape.size()) + " axes but \"chunks\" has " +
                   std::to_string(meta.chunks.size()));
  }
  const auto dtype = as_text(o.if_contains("dtype"));
  if (!dtype) return corrupt(".zarray: \"dtype\" must be a string");
  if (auto s = parse_dtype(*dtype, meta); !s) return s.error();
  // Chunks are decoded whole: bound one chunk so a hostile header cannot make us allocate much.
  constexpr std::uint64_t kMaxChunkBytes = std::uint64_t{1} << 31;
  std::uint64_t chunk_bytes = meta.item_bytes();
  for (std::int64_t c : meta.chunks) {
    if (chunk_bytes > kMaxChunkBytes / static_cast<std::uint64_t>(c)) {
      return core::make_error(core::ErrorCode::kResourceExhausted, ".zarray: one chunk would exceed 2 GiB");
    }
    chunk_bytes *= static_cast<std::uint64_t>(c);
  }
  const auto order = as_text(o.if_contains("order"));
  if (order && *order != "C") return unsupported(".zarray: order \"" + std::string(*order) + "\" is not supported (C only)");
  if (const json::value* filters = o.if_contains("filters"); filters != nullptr && !filters->is_null()) {
    if (!filters->is_array() || !filters->as_array().empty()) return unsupported(".zarray: filters are not supported");
  }
  if (auto s = parse_compressor(o.if_contains("compressor"), meta); !s) return s.error();
  if (auto s = parse_fill_value(o.if_contains("fill_value"), meta); !s) return s.error();
  if (const json::value* sep = o.if_contains("dimension_separator"); sep != nullptr && !sep->is_null()) {
    const auto s = as_text(sep);
    if (!s || (*s != "." && *s != "/")) return corrupt(".zarray: dimension_separator must be \".\" or \"/\"");
    meta.dimension_separator = (*s)[0];
  }
  return meta;
}

core::Result<std::vector<ZarrAxis>> default_axes(int rank) {
  if (rank < 2 || rank > 5) {
    return unsupported("arrays of rank " + std::to_string(rank) + " are not supported (2 to 5 axes: [t][c][z]yx)");
  }
  static const char* kNames[5] = {"t", "c", "z", "y", "x"};
  std::vector<ZarrAxis> axes;
  for (int i = 5 - rank; i < 5; ++i) {
    ZarrAxis axis;
    axis.name = kNames[i];
    axis.kind = i == 0 ? AxisKind::kTime : i == 1 ? AxisKind::kChannel : AxisKind::kSpace;
    axes.push_back(axis);
  }
  return axes;
}

namespace {

// Product of the "scale" transforms of a coordinateTransformations list ("translation" ignored).
core::Status apply_scales(const json::value* transforms, std::vector<double>& scale) {
  if (transforms == nullptr || transforms->is_null() || scale.empty()) return {};
  if (!transforms->is_array()) return corrupt(".zattrs: coordinateTransformations must be an array");
  for (const json::value& t : transforms->as_array()) {
    if (!t.is_object()) return corrupt(".zattrs: a coordinate transformation is not an object");
    const auto type = as_text(t.as_object().if_contains("type"));
    if (!type || *type != "scale") continue;
    const json::value* values = t.as_object().if_contains("scale");
    if (values == nullptr || !values->is_array() || values->as_array().size() != scale.size()) {
      return corrupt(".zattrs: a scale transformation must list one factor per axis");
    }
    for (std::size_t i = 0; i < scale.size(); ++i) {
      const auto f = as_number(values->as_array()[i]);
      if (!f || !std::isfinite(*f) || *f <= 0.0) return corrupt(".zattrs: scale factors must be positive numbers");
      scale[i] *= *f;
    }
  }
  return {};
}

bool safe_relative_path(std::string_view p) {
  if (p.empty() || p.front() == '/' || p.find('\\') != std::string_view::npos || p.find('\0') != std::string_view::npos) {
    return false;
  }
  std::size_t start = 0;
  while (start <= p.size()) {
    const std::size_t end = std::min(p.find('/', start), p.size());
    const std::string_view part = p.substr(start, end - start);
    if (part == ".." || part.empty()) return false;
    start = end + 1;
  }
  return true;
}

std::optional<std::uint32_t> parse_hex_color(std::string_view s) {
  if (!s.empty() && s.front() == '#') s.remove_prefix(1);
  if (s.size() != 6) return std::nullopt;
  std::uint32_t v = 0;
  for (char ch : s) {
    v <<= 4;
    if (ch >= '0' && ch <= '9') v |= static_cast<std::uint32_t>(ch - '0');
    else if (ch >= 'a' && ch <= 'f') v |= static_cast<std::uint32_t>(ch - 'a' + 10);
    else if (ch >= 'A' && ch <= 'F') v |= static_cast<std::uint32_t>(ch - 'A' + 10);
    else return std::nullopt;
  }
  return v;
}

}  // namespace

core::Result<OmeMultiscales> parse_ome_multiscales(std::string_view text, int rank) {
  auto parsed = parse_object(text, ".zattrs");
  if (!parsed) return parsed.error();
  const json::object& root = parsed.value();
  const json::value* list = root.if_contains("multiscales");
  if (list == nullptr || !list->is_array() || list->as_array().empty() || !list->as_array()[0].is_object()) {
    return corrupt(".zattrs: no \"multiscales\" list");
  }
  const json::object& ms = list->as_array()[0].as_object();
  OmeMultiscales out;
  if (auto name = as_text(ms.if_contains("name"))) out.name = std::string(*name);

  const json::value* axes = ms.if_contains("axes");
  if (axes == nullptr || axes->is_null()) {
    if (rank != 0) {
      auto d = default_axes(rank);
      if (!d) return d.error();
      out.axes = std::move(d.value());
    }
  } else {
    if (!axes->is_array()) return corrupt(".zattrs: \"axes\" must be an array");
    for (const json::value& a : axes->as_array()) {
      ZarrAxis axis;
      std::optional<std::string_view> type;
      std::optional<std::string_view> unit;
      if (a.is_string()) {  // v0.3: names only
        axis.name = to_lower(*as_text(&a));
      } else if (a.is_object()) {
        const auto name = as_text(a.as_object().if_contains("name"));
        if (!name) return corrupt(".zattrs: an axis has no name");
        axis.name = to_lower(*name);
        type = as_text(a.as_object().if_contains("type"));
        unit = as_text(a.as_object().if_contains("unit"));
      } else {
        return corrupt(".zattrs: an axis is neither a name nor an object");
      }
      if (type ? *type == "time" : axis.name == "t") {
        axis.kind = AxisKind::kTime;
      } else if (type ? *type == "channel" : axis.name == "c") {
        axis.kind = AxisKind::kChannel;
      } else if (type ? *type == "space" : (axis.name == "x" || axis.name == "y" || axis.name == "z")) {
        axis.kind = AxisKind::kSpace;
        if (axis.name != "x" && axis.name != "y" && axis.name != "z") {
          return unsupported(".zattrs: space axis \"" + axis.name + "\" is not supported (x, y, z)");
        }
        if (unit) axis.um_per_unit = micrometres_per_unit(*unit);
      } else {
        return unsupported(".zattrs: axis \"" + axis.name + "\" of an unknown type is not supported");
      }
      for (const ZarrAxis& other : out.axes) {
        if (other.name == axis.name) return corrupt(".zattrs: axis \"" + axis.name + "\" appears twice");
      }
      out.axes.push_back(std::move(axis));
    }
  }
  if (rank != 0 && static_cast<int>(out.axes.size()) != rank) {
    return corrupt(".zattrs: " + std::to_string(out.axes.size()) + " axes for arrays of rank " + std::to_string(rank));
  }

  const json::value* datasets = ms.if_contains("datasets");
  if (datasets == nullptr || !datasets->is_array() || datasets->as_array().empty()) {
    return corrupt(".zattrs: the multiscale lists no datasets");
  }
  if (datasets->as_array().size() > kMaxLevels) return corrupt(".zattrs: too many resolution levels");
  // Without axes (rank unknown) scales are left empty: the caller parses again with the rank.
  const std::size_t scale_rank = out.axes.size();
  std::vector<double> global(scale_rank, 1.0);
  if (auto s = apply_scales(ms.if_contains("coordinateTransformations"), global); !s) return s.error();
  for (const json::value& d : datasets->as_array()) {
    if (!d.is_object()) return corrupt(".zattrs: a dataset entry is not an object");
    const auto path = as_text(d.as_object().if_contains("path"));
    if (!path || !safe_relative_path(*path)) return corrupt(".zattrs: a dataset path is missing or leaves the group");
    ZarrLevel level;
    level.path = std::string(*path);
    level.scale.assign(scale_rank, 1.0);
    if (auto s = apply_scales(d.as_object().if_contains("coordinateTransformations"), level.scale); !s) return s.error();
    for (std::size_t i = 0; i < level.scale.size(); ++i) level.scale[i] *= global[i];
    out.levels.push_back(std::move(level));
  }

  if (const json::value* omero = root.if_contains("omero"); omero != nullptr && omero->is_object()) {
    if (const json::value* channels = omero->as_object().if_contains("channels"); channels != nullptr && channels->is_array()) {
      for (const json::value& c : channels->as_array()) {
        OmeroChannel channel;
        if (c.is_object()) {
          if (auto label = as_text(c.as_object().if_contains("label"))) channel.label = std::string(*label);
          if (auto color = as_text(c.as_object().if_contains("color"))) channel.rgb = parse_hex_color(*color);
        }
        out.channels.push_back(std::move(channel));
      }
    }
  }
  return out;
}

}  // namespace fluocast::io
