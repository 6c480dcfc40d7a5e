#pragma once
// The long jobs of one session (movie export now; segmentation, colorization and dataset loading
// can use the same table): ids, who started them, a cancel flag the job's steps poll, and the
// generic JobProgress message. Strand-only, like the rest of a session's state. Bounded.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/result.hpp"
#include "session/outbound_message.hpp"

namespace fluocast::session {

struct JobEntry {
  std::uint64_t id = 0;
  std::uint64_t client = 0;  // the client that started it (receives its progress)
  std::string kind;          // "movie", "segmentation", ...
  std::string title;         // short human label ("Movie, 36 frames")
  std::uint64_t request_seq = 0;
  bool cancellable = true;
  std::shared_ptr<std::atomic<bool>> cancelled = std::make_shared<std::atomic<bool>>(false);
};

enum class JobState : std::uint8_t { kRunning, kDone, kFailed, kCancelled };

class JobTable {
 public:
  explicit JobTable(std::size_t max_jobs = 16) : max_jobs_(max_jobs) {}

  // A new running job, or kResourceExhausted when the session already runs max_jobs.
  core::Result<JobEntry> start(std::uint64_t client, std::string kind, std::uint64_t request_seq, bool cancellable = true);
  const JobEntry* find(std::uint64_t id) const;
  // Sets the job's cancel flag. kNotFound for unknown ids, kPermissionDenied when `client` did
  // not start it and `may_cancel_any` is false, kUnsupported for jobs that cannot be cancelled.
  core::Status cancel(std::uint64_t id, std::uint64_t client, bool may_cancel_any);
  // Sets the cancel flag of every job of `client` (it left); returns how many.
  std::size_t cancel_all_of(std::uint64_t client);
  void cancel_all();
  void finish(std::uint64_t id);
  std::size_t running() const { return jobs_.size(); }

 private:
  const std::size_t max_jobs_;
  std::vector<JobEntry> jobs_;
};

// Job ids unique in the process, from 2^40 (label job ids count from 1 in label_handler.cpp):
// movie exports and selection jobs both draw from it, so CancelJob and the client job list never
// confuse two jobs.
std::uint64_t next_job_id();

// ServerMessage{job_progress} (the lead's generic JobProgress) for `job`. `fraction` is clamped
// to [0, 1]; every state but kRunning ends the job.
OutboundMessage job_progress_message(const JobEntry& job, double fraction, const std::string& message, JobState state);

}  // namespace fluocast::session
