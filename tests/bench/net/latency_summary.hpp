#pragma once
// Order statistics of latency samples for the network benchmarks' JSON (median, p95, mean, range).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>
#include <vector>

namespace fluocast::bench {

// Linear interpolation between the two nearest ranks; 0 for no samples.
inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const auto hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
}

struct LatencySummary {
  double median = 0, p95 = 0, min = 0, max = 0, mean = 0;
  std::size_t count = 0;
};

inline LatencySummary summarize(const std::vector<double>& v) {
  LatencySummary s;
  s.count = v.size();
  if (v.empty()) return s;
  s.median = percentile(v, 0.5);
  s.p95 = percentile(v, 0.95);
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  s.min = *lo;
  s.max = *hi;
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  return s;
}

// {"count":..,"median_ms":..,"p95_ms":..,"mean_ms":..,"min_ms":..,"max_ms":..}, two decimals.
inline std::string json(const LatencySummary& s) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(2);
  o << "{\"count\":" << s.count << ",\"median_ms\":" << s.median << ",\"p95_ms\":" << s.p95 << ",\"mean_ms\":" << s.mean
    << ",\"min_ms\":" << s.min << ",\"max_ms\":" << s.max << "}";
  return o.str();
}

}  // namespace fluocast::bench
