#pragma once
// Per-stroke undo/redo of one channel's mask (plain data; the session owns one per channel).
// Snapshots are run-length encoded (selections are mostly long runs of 0 or 255) and the history
// is bounded by entry count and bytes: the oldest steps are dropped first.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::segment {

struct MaskHistoryLimits {
  std::size_t max_steps = 32;
  std::size_t max_bytes = 256u << 20;
};

class MaskHistory {
 public:
  explicit MaskHistory(MaskHistoryLimits limits = {}) : limits_(limits) {}

  // Call before applying a stroke with the mask as it is now; clears the redo branch.
  core::Status record(const core::Volume& mask_before);
  bool can_undo() const { return !undo_.empty(); }
  bool can_redo() const { return !redo_.empty(); }
  // Returns the mask to restore; `current` goes on the other stack. Nothing to undo → kNotFound.
  core::Result<core::Volume> undo(const core::Volume& current);
  core::Result<core::Volume> redo(const core::Volume& current);
  std::size_t undo_steps() const { return undo_.size(); }
  std::size_t redo_steps() const { return redo_.size(); }
  std::size_t bytes() const;

 private:
  struct Snapshot {
    glm::ivec3 dims{0};
    glm::dvec3 spacing{1.0};
    std::vector<std::uint8_t> runs;  // (count-1, value) pairs, count ≤ 256
  };
  static core::Result<Snapshot> encode(const core::Volume& mask);
  static core::Volume decode(const Snapshot& s);
  void trim();

  MaskHistoryLimits limits_;
  std::deque<Snapshot> undo_;
  std::deque<Snapshot> redo_;
};

}  // namespace fluocast::segment
