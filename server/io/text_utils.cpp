#include "io/text_utils.hpp"

#include <cctype>
#include <charconv>
#include <cmath>

namespace fluocast::io {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string to_lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::optional<double> parse_double(std::string_view s) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  double value = 0.0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size() || !std::isfinite(value)) return std::nullopt;
  return value;
}

std::optional<long long> parse_integer(std::string_view s) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  long long value = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return value;
}

std::optional<double> micrometres_per_unit(std::string_view raw) {
  const std::string u = to_lower(trim(raw));
  if (u == "um" || u == "µm" || u == "\xb5m" || u == "μm" || u == "micron" || u == "microns" || u == "micrometer" ||
      u == "micrometre" || u == "\\u00b5m")
    return 1.0;
  if (u == "nm" || u == "nanometer" || u == "nanometre") return 1e-3;
  if (u == "mm" || u == "millimeter" || u == "millimetre") return 1e3;
  if (u == "cm" || u == "centimeter" || u == "centimetre") return 1e4;
  if (u == "m" || u == "meter" || u == "metre") return 1e6;
  if (u == "inch" || u == "in") return 25400.0;
  if (u == "å" || u == "angstrom" || u == "\xc5") return 1e-4;
  if (u == "pm") return 1e-6;
  return std::nullopt;
}

bool natural_less(std::string_view a, std::string_view b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool db = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (da && db) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      // Compare by value without overflow: strip leading zeros, then length, then digits.
      std::size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      const auto na = a.substr(is, ie - is), nb = b.substr(js, je - js);
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      if (ie - i != je - j) return ie - i < je - j;  // "01" after "1"
      i = ie;
      j = je;
      continue;
    }
    if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
    ++i;
    ++j;
  }
  return a.size() - i < b.size() - j;
}

bool plausible_voxel_um(double um) { return std::isfinite(um) && um > 1e-6 && um < 1e7; }

std::string mib_text(std::uint64_t bytes) {
  return std::to_string(static_cast<long long>(std::ceil(static_cast<double>(bytes) / 1048576.0))) + " MiB";
}

}  // namespace fluocast::io
