#pragma once
// Progress and cancellation of one long read (opening a dataset, issue #7). The reading thread
// declares how many bytes it will produce, counts them as planes or chunks arrive and polls for
// cancellation between them; the owner (a session) may cancel from any thread and hears about
// progress at most once per `min_interval`, on the reading thread. One token per read, passed in
// explicitly (never stored by a reader beyond the call that received it).
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>

#include "core/dataset.hpp"
#include "core/result.hpp"

namespace fluocast::io {

class ReadProgress {
 public:
  // Called with the fraction done (0..1) on the reading thread; must not block for long.
  using Report = std::function<void(double fraction)>;
  explicit ReadProgress(Report report = {}, std::chrono::milliseconds min_interval = std::chrono::milliseconds(100));

  // Any thread. A cancelled read stops at its next plane or chunk with ErrorCode::kCancelled.
  void cancel() noexcept { cancelled_.store(true, std::memory_order_relaxed); }
  bool cancelled() const noexcept { return cancelled_.load(std::memory_order_relaxed); }

  // Reading thread: more bytes are to be read (totals add up over a read's stages).
  void expect(std::uint64_t bytes) noexcept { total_.fetch_add(bytes, std::memory_order_relaxed); }
  // Reading thread: `bytes` more are read. Reports when min_interval has passed since the last
  // report; returns kCancelled once cancel() was called (the reader returns it as is).
  core::Status advance(std::uint64_t bytes);
  // kCancelled when cancel() was called, else ok.
  core::Status check() const;

  double fraction() const noexcept;
  std::uint64_t reports() const noexcept { return reports_.load(std::memory_order_relaxed); }

 private:
  Report report_;
  const std::chrono::steady_clock::duration min_interval_;
  std::atomic<bool> cancelled_{false};
  std::atomic<std::uint64_t> total_{0};
  std::atomic<std::uint64_t> done_{0};
  std::atomic<std::uint64_t> reports_{0};
  std::chrono::steady_clock::time_point last_report_{};  // reading thread only
};

// The same checks for readers handed no token (progress == nullptr): always ok, counts nothing.
inline void expect_bytes(ReadProgress* progress, std::uint64_t bytes) {
  if (progress != nullptr) progress->expect(bytes);
}
inline core::Status advance_bytes(ReadProgress* progress, std::uint64_t bytes) {
  return progress != nullptr ? progress->advance(bytes) : core::Status{};
}
inline core::Status check_cancelled(ReadProgress* progress) {
  return progress != nullptr ? progress->check() : core::Status{};
}

// A TimepointSource that can count its bytes and stop early (the io readers' sources).
class ProgressiveSource : public core::TimepointSource {
 public:
  core::Result<std::shared_ptr<const core::Timepoint>> read(int t) override { return read_reporting(t, nullptr); }
  // `progress` may be null; it is used only during this call.
  virtual core::Result<std::shared_ptr<const core::Timepoint>> read_reporting(int t, ReadProgress* progress) = 0;
};

// Reads timepoint t of `source`, through read_reporting() when it is a ProgressiveSource (any
// other source reads at once and counts nothing).
core::Result<std::shared_ptr<const core::Timepoint>> read_timepoint(core::TimepointSource& source, int t,
                                                                    ReadProgress* progress);

}  // namespace fluocast::io
