#pragma once
// Helpers for streamed channels (issue #9 p3: core::Volume::is_streamed, voxels read box by box
// from the file because a timepoint exceeds the host memory budget). Paths that need a channel's
// every voxel in memory check here and answer a clear error instead of touching empty storage.
#include <string>
#include <string_view>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::core {

inline bool any_streamed(const Timepoint& timepoint) {
  for (const auto& channel : timepoint.channels) {
    if (channel && channel->is_streamed()) return true;
  }
  return false;
}

// `what` names the operation ("labels", "this view"): it needs the whole channel in memory.
inline Error streamed_channel_error(std::string_view what) {
  return make_error(ErrorCode::kUnsupported,
                    std::string(what) +
                        " needs the whole channel in memory, but this dataset's timepoints are larger than the host "
                        "memory budget and are streamed from disk brick by brick; raise --cache-mb above the "
                        "timepoint's size to load them whole");
}

inline Status require_in_memory(const Volume& volume, std::string_view what) {
  if (volume.is_streamed()) return streamed_channel_error(what);
  return {};
}

inline Status require_in_memory(const Timepoint& timepoint, std::string_view what) {
  if (any_streamed(timepoint)) return streamed_channel_error(what);
  return {};
}

}  // namespace fluocast::core
