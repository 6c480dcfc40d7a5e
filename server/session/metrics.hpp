#pragma once
// Latency and size histograms for GET /metrics (Prometheus histogram format). observe() is a
// handful of relaxed atomic adds with no lock and no allocation, so frame paths can call it on
// every frame from any thread; the text is built only when /metrics is scraped.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace fluocast::session {

class Histogram {
 public:
  static constexpr std::size_t kMaxBuckets = 24;
  // `upper_bounds` ascending, at most kMaxBuckets (the +Inf bucket is implicit).
  explicit Histogram(std::span<const double> upper_bounds);

  // Negative and non-finite values are ignored.
  void observe(double value);
  std::uint64_t count() const { return count_.load(std::memory_order_relaxed); }
  double sum() const;
  // Cumulative count of observations <= upper_bounds[bucket] (bucket == bucket_count(): all).
  std::uint64_t cumulative(std::size_t bucket) const;
  std::size_t bucket_count() const { return bucket_count_; }

  // Appends HELP, TYPE and the _bucket/_sum/_count lines of `name`.
  void write_prometheus(std::string& out, std::string_view name, std::string_view help) const;

 private:
  std::array<double, kMaxBuckets> bounds_{};
  std::size_t bucket_count_ = 0;
  std::array<std::atomic<std::uint64_t>, kMaxBuckets + 1> counts_{};  // non-cumulative; last = +Inf
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::uint64_t> sum_micro_{0};  // sum * 1e6: an integer add, no CAS loop on a double
};

// The process's frame histograms (shared by every session through SessionServices).
struct SessionMetrics {
  SessionMetrics();
  Histogram render_ms;          // GPU render time of each frame
  Histogram encode_ms;          // JPEG encode time of each frame
  Histogram input_to_frame_ms;  // an input's arrival to the ack of the first frame showing it
  Histogram frame_bytes;        // encoded size of each frame
  void write_prometheus(std::string& out) const;
};

}  // namespace fluocast::session
