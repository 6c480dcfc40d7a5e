#pragma once
// A session's label state for issue #8 (strand-only plain data): the running label job, if any,
// and the finished label set the clients see (per-timepoint labels, components, colours, tracks,
// and how they are shown). The GL textures live on the render thread under the session's key.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "label/live_result.hpp"

namespace fluocast::session {

struct LabelJob {
  std::uint64_t job_id = 0;  // 0 = none running
  bool tracking = false;
  label::ComponentsOf components_of = label::ComponentsOf::kNone;  // components jobs run off the strand
  int channel = 0;
  int first_timepoint = 0;
  int last_timepoint = 0;
  // Set by a cancel; the render thread's slices check it and stop (the GL objects die there).
  std::shared_ptr<std::atomic<bool>> cancelled;
  std::chrono::steady_clock::time_point last_progress{};
  std::uint64_t request_seq = 0;  // the ClientMessage that started it
  std::uint64_t client_id = 0;
};

struct LabelSet {
  std::uint64_t id = 0;  // 0 = none
  std::uint64_t job_id = 0;
  int channel = 0;
  label::LiveLabelResult result;  // result.labels moved into `volumes`
  // Per timepoint of the range, shared with the render thread's uploads when the time slider moves.
  std::vector<std::shared_ptr<const label::LabelVolume>> volumes;
  std::size_t displayed = 0;  // index into volumes / result.components
  bool in_range = true;       // the session's timepoint lies in the set's range (else hidden)
  bool show = true;
  bool mip_shaded = false;
  std::uint32_t highlighted = 0;
  std::uint64_t revision = 0;  // bumps when the uploaded labels or colours change
  int displayed_timepoint() const { return result.first_timepoint + static_cast<int>(displayed); }
};

struct LabelState {
  LabelJob job;
  LabelSet set;
};

}  // namespace fluocast::session
