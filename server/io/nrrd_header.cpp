#include "io/nrrd_header.hpp"

#include <cmath>
#include <vector>

#include "io/text_utils.hpp"

namespace fluocast::io {

namespace {
core::Error bad(const std::string& what) { return core::make_error(core::ErrorCode::kCorruptData, "NRRD header: " + what); }

std::vector<std::string> split_words(std::string_view s) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    if (i >= s.size()) break;
    if (s[i] == '"') {  // quoted (space units)
      const auto end = s.find('"', i + 1);
      out.emplace_back(s.substr(i + 1, end == std::string_view::npos ? std::string_view::npos : end - i - 1));
      i = end == std::string_view::npos ? s.size() : end + 1;
      continue;
    }
    if (s[i] == '(') {  // a vector "(a,b,c)"
      const auto end = s.find(')', i);
      out.emplace_back(s.substr(i, end == std::string_view::npos ? std::string_view::npos : end - i + 1));
      i = end == std::string_view::npos ? s.size() : end + 1;
      continue;
    }
    std::size_t j = i;
    while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j]))) ++j;
    out.emplace_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

std::optional<double> vector_norm(std::string_view v) {
  if (v.size() < 2 || v.front() != '(' || v.back() != ')') return std::nullopt;
  v = v.substr(1, v.size() - 2);
  double sum = 0.0;
  while (!v.empty()) {
    const auto comma = v.find(',');
    auto value = parse_double(v.substr(0, comma));
    if (!value) return std::nullopt;
    sum += *value * *value;
    v = comma == std::string_view::npos ? std::string_view{} : v.substr(comma + 1);
  }
  return std::sqrt(sum);
}

bool is_spatial_kind(const std::string& kind) {
  return kind == "domain" || kind == "space" || kind == "???" || kind == "none" || kind.empty();
}
}  // namespace

core::Result<NrrdHeader> parse_nrrd_header(std::string_view text) {
  if (text.substr(0, 7) != "NRRD000" || text.size() < 9) return bad("missing NRRD magic");
  NrrdHeader h;
  std::optional<std::string> type, encoding, endian;
  std::vector<long long> sizes;
  std::vector<std::string> kinds, spacings, directions, units;
  int dimension = 0;
  std::size_t pos = text.find('\n');
  bool ended = false;
  while (pos != std::string_view::npos && pos + 1 <= text.size()) {
    const std::size_t start = pos + 1;
    const std::size_t eol = text.find('\n', start);
    if (eol == std::string_view::npos) break;
    std::string_view line = text.substr(start, eol - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = eol;
    if (line.empty()) {
      h.header_bytes = eol + 1;
      ended = true;
      break;
    }
    if (line.front() == '#') continue;
    const auto colon = line.find(": ");
    if (colon == std::string_view::npos) continue;  // key:=value pairs and junk are ignored
    const std::string key = to_lower(trim(line.substr(0, colon)));
    const std::string_view value = trim(line.substr(colon + 2));
    if (key == "type") type = to_lower(value);
    else if (key == "encoding") encoding = to_lower(value);
    else if (key == "endian") endian = to_lower(value);
    else if (key == "dimension") dimension = static_cast<int>(parse_integer(value).value_or(0));
    else if (key == "sizes") {
      for (const auto& w : split_words(value)) {
        auto v = parse_integer(w);
        if (!v || *v <= 0) return bad("sizes must be positive integers");
        sizes.push_back(*v);
      }
    } else if (key == "kinds") kinds = split_words(value);
    else if (key == "spacings") spacings = split_words(value);
    else if (key == "space directions") directions = split_words(value);
    else if (key == "space units") units = split_words(value);
    else if (key == "data file" || key == "datafile") h.data_file = std::string(value);
    else if (key == "byte skip" || key == "byteskip") {
      auto v = parse_integer(value);
      if (!v || *v < -1) return bad("byte skip is invalid");
      h.byte_skip = *v;
    }
  }
  if (!ended) return bad("the header has no terminating blank line (truncated?)");
  if (dimension < 2 || dimension > 5) return bad("dimension must be 2 to 5");
  if (static_cast<int>(sizes.size()) != dimension) return bad("sizes does not list `dimension` values");
  if (!type) return bad("type is missing");
  const std::string& t = *type;
  if (t == "uchar" || t == "unsigned char" || t == "uint8" || t == "uint8_t") h.type = core::DataType::kU8;
  else if (t == "ushort" || t == "unsigned short" || t == "unsigned short int" || t == "uint16" || t == "uint16_t")
    h.type = core::DataType::kU16;
  else if (t == "float") h.type = core::DataType::kF32;
  else return core::make_error(core::ErrorCode::kUnsupported, "NRRD type " + t + " is not supported (uint8, uint16, float)");
  const std::string enc = encoding.value_or("raw");
  if (enc == "gzip" || enc == "gz") h.gzip = true;
  else if (enc != "raw") return core::make_error(core::ErrorCode::kUnsupported, "NRRD encoding " + enc + " is not supported (raw, gzip)");
  h.big_endian = endian && *endian == "big";

  // Axis roles.
  kinds.resize(static_cast<std::size_t>(dimension));
  for (auto& k : kinds) k = to_lower(k);
  std::size_t first_space = 0;
  if (!is_spatial_kind(kinds[0]) && kinds[0] != "time" && dimension >= 3) {
    h.channels = sizes[0];
    h.channels_interleaved = true;
    first_space = 1;
  }
  std::vector<std::size_t> space;
  for (std::size_t a = first_space; a < sizes.size(); ++a) {
    if (kinds[a] == "time" && a == sizes.size() - 1 && space.size() >= 2) {
      h.timepoints = sizes[a];
    } else if (!is_spatial_kind(kinds[a]) && a == sizes.size() - 1 && space.size() >= 2 && !h.channels_interleaved) {
      h.channels = sizes[a];
    } else if (space.size() < 3) {
      space.push_back(a);
    } else {
      return core::make_error(core::ErrorCode::kUnsupported, "NRRD with more than 3 spatial axes is not supported");
    }
  }
  if (space.size() < 2) return bad("fewer than two spatial axes");
  h.size_x = sizes[space[0]];
  h.size_y = sizes[space[1]];
  h.size_z = space.size() > 2 ? sizes[space[2]] : 1;

  // Spacing: spacings per axis or the norm of the space direction vectors (one per spatial axis,
  // "none" for the others). Without space units the values are taken as micrometres.
  std::vector<std::optional<double>> axis_spacing(sizes.size());
  if (!spacings.empty()) {
    for (std::size_t a = 0; a < spacings.size() && a < sizes.size(); ++a) axis_spacing[a] = parse_double(spacings[a]);
  } else if (!directions.empty()) {
    std::size_t d = 0;
    for (std::size_t a = 0; a < sizes.size() && d < directions.size(); ++a, ++d) {
      axis_spacing[a] = directions[d] == "none" ? std::nullopt : vector_norm(directions[d]);
    }
  }
  for (std::size_t i = 0; i < space.size(); ++i) {
    auto s = axis_spacing[space[i]];
    if (!s) continue;
    double factor = 1.0;
    if (i < units.size()) {
      auto u = micrometres_per_unit(units[i]);
      if (!u) continue;
      factor = *u;
    }
    h.spacing_um[i] = std::abs(*s) * factor;
  }
  return h;
}

}  // namespace fluocast::io
