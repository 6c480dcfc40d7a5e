#include "session/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace fluocast::session {

namespace {

constexpr std::array<double, 14> kMillisecondBounds{1, 2, 5, 10, 20, 33, 50, 75, 100, 150, 250, 500, 1000, 2500};
constexpr std::array<double, 12> kByteBounds{1024,   4096,   16384,   32768,   65536,   131072,
                                             262144, 524288, 1048576, 2097152, 4194304, 8388608};

std::string format_number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.15g", value);
  return text;
}

}  // namespace

Histogram::Histogram(std::span<const double> upper_bounds) {
  bucket_count_ = std::min(upper_bounds.size(), kMaxBuckets);
  std::copy_n(upper_bounds.begin(), bucket_count_, bounds_.begin());
}

void Histogram::observe(double value) {
  if (!std::isfinite(value) || value < 0.0) return;
  const double* first = bounds_.data();
  const auto bucket = static_cast<std::size_t>(std::lower_bound(first, first + bucket_count_, value) - first);
  counts_[bucket].fetch_add(1, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  sum_micro_.fetch_add(static_cast<std::uint64_t>(std::llround(value * 1e6)), std::memory_order_relaxed);
}

double Histogram::sum() const { return static_cast<double>(sum_micro_.load(std::memory_order_relaxed)) / 1e6; }

std::uint64_t Histogram::cumulative(std::size_t bucket) const {
  std::uint64_t total = 0;
  for (std::size_t i = 0; i <= bucket && i <= bucket_count_; ++i) total += counts_[i].load(std::memory_order_relaxed);
  return total;
}

void Histogram::write_prometheus(std::string& out, std::string_view name, std::string_view help) const {
  const std::string base(name);
  out += "# HELP " + base + " " + std::string(help) + "\n# TYPE " + base + " histogram\n";
  // Each bucket is read once; +Inf and _count are the sum of what was read, so a scrape that races
  // with observe() is still self-consistent (cumulative buckets never decrease).
  std::uint64_t running = 0;
  for (std::size_t i = 0; i < bucket_count_; ++i) {
    running += counts_[i].load(std::memory_order_relaxed);
    out += base + "_bucket{le=\"" + format_number(bounds_[i]) + "\"} " + std::to_string(running) + "\n";
  }
  running += counts_[bucket_count_].load(std::memory_order_relaxed);
  out += base + "_bucket{le=\"+Inf\"} " + std::to_string(running) + "\n";
  out += base + "_sum " + format_number(sum()) + "\n";
  out += base + "_count " + std::to_string(running) + "\n";
}

SessionMetrics::SessionMetrics()
    : render_ms(kMillisecondBounds),
      encode_ms(kMillisecondBounds),
      input_to_frame_ms(kMillisecondBounds),
      frame_bytes(kByteBounds) {}

void SessionMetrics::write_prometheus(std::string& out) const {
  render_ms.write_prometheus(out, "fluocast_render_ms", "Render time per frame in milliseconds.");
  encode_ms.write_prometheus(out, "fluocast_encode_ms", "JPEG encode time per frame in milliseconds.");
  input_to_frame_ms.write_prometheus(
      out, "fluocast_input_to_frame_ms",
      "Milliseconds from an input's arrival to the client's ack of the first frame showing it.");
  frame_bytes.write_prometheus(out, "fluocast_frame_bytes", "Encoded frame size in bytes.");
}

}  // namespace fluocast::session
