#include "session/job_table.hpp"

#include <algorithm>

#include "fluocast/v1/fluocast.pb.h"
#include "session/wire_format.hpp"

namespace fluocast::session {

core::Result<JobEntry> JobTable::start(std::uint64_t client, std::string kind, std::uint64_t request_seq,
                                       bool cancellable) {
  if (jobs_.size() >= max_jobs_) {
    return core::make_error(core::ErrorCode::kResourceExhausted, "too many jobs are running in this session");
  }
  JobEntry job;
  job.id = next_job_id();
  job.client = client;
  job.kind = std::move(kind);
  job.request_seq = request_seq;
  job.cancellable = cancellable;
  jobs_.push_back(job);
  return job;
}

const JobEntry* JobTable::find(std::uint64_t id) const {
  for (const auto& job : jobs_) {
    if (job.id == id) return &job;
  }
  return nullptr;
}

core::Status JobTable::cancel(std::uint64_t id, std::uint64_t client, bool may_cancel_any) {
  const JobEntry* job = find(id);
  if (job == nullptr) return core::make_error(core::ErrorCode::kNotFound, "no such job");
  if (job->client != client && !may_cancel_any) {
    return core::make_error(core::ErrorCode::kPermissionDenied, "only the client that started a job may cancel it");
  }
  if (!job->cancellable) return core::make_error(core::ErrorCode::kUnsupported, "this job cannot be cancelled");
  job->cancelled->store(true);
  return {};
}

std::size_t JobTable::cancel_all_of(std::uint64_t client) {
  std::size_t n = 0;
  for (auto& job : jobs_) {
    if (job.client == client && job.cancellable) {
      job.cancelled->store(true);
      ++n;
    }
  }
  return n;
}

void JobTable::cancel_all() {
  for (auto& job : jobs_) job.cancelled->store(true);
}

void JobTable::finish(std::uint64_t id) {
  std::erase_if(jobs_, [id](const JobEntry& job) { return job.id == id; });
}

std::uint64_t next_job_id() {
  // Far above the label module's ids (which count from 1), so CancelJob finds one owner.
  static std::atomic<std::uint64_t> next{1ull << 40};
  return next.fetch_add(1);
}

OutboundMessage job_progress_message(const JobEntry& job, double fraction, const std::string& message, JobState state) {
  fluocast::v1::ServerMessage out;
  auto* p = out.mutable_job_progress();
  p->set_job_id(job.id);
  p->set_kind(job.kind);
  p->set_title(job.title);
  switch (state) {
    case JobState::kRunning: p->set_state(fluocast::v1::JOB_STATE_RUNNING); break;
    case JobState::kDone: p->set_state(fluocast::v1::JOB_STATE_DONE); break;
    case JobState::kFailed: p->set_state(fluocast::v1::JOB_STATE_FAILED); break;
    case JobState::kCancelled: p->set_state(fluocast::v1::JOB_STATE_CANCELLED); break;
  }
  p->set_fraction(static_cast<float>(std::clamp(fraction, 0.0, 1.0)));
  p->set_message(message);
  p->set_cancellable(job.cancellable && state == JobState::kRunning);
  p->set_request_seq(job.request_seq);
  p->set_client_id(job.client);
  return control_message(out);
}

}  // namespace fluocast::session
