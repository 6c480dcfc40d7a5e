#include "io/read_progress.hpp"

#include <algorithm>

namespace fluocast::io {

ReadProgress::ReadProgress(Report report, std::chrono::milliseconds min_interval)
    : report_(std::move(report)), min_interval_(min_interval) {}

core::Status ReadProgress::check() const {
  if (cancelled()) return core::make_error(core::ErrorCode::kCancelled, "loading was cancelled");
  return {};
}

core::Status ReadProgress::advance(std::uint64_t bytes) {
  done_.fetch_add(bytes, std::memory_order_relaxed);
  if (report_) {
    const auto now = std::chrono::steady_clock::now();
    if (reports_.load(std::memory_order_relaxed) == 0 || now - last_report_ >= min_interval_) {
      last_report_ = now;
      reports_.fetch_add(1, std::memory_order_relaxed);
      report_(fraction());
    }
  }
  return check();
}

double ReadProgress::fraction() const noexcept {
  const std::uint64_t total = total_.load(std::memory_order_relaxed);
  if (total == 0) return 0.0;
  return std::clamp(static_cast<double>(done_.load(std::memory_order_relaxed)) / static_cast<double>(total), 0.0, 1.0);
}

core::Result<std::shared_ptr<const core::Timepoint>> read_timepoint(core::TimepointSource& source, int t,
                                                                    ReadProgress* progress) {
  if (auto s = check_cancelled(progress); !s) return s.error();
  if (auto* progressive = dynamic_cast<ProgressiveSource*>(&source); progressive != nullptr) {
    return progressive->read_reporting(t, progress);
  }
  return source.read(t);
}

}  // namespace fluocast::io
