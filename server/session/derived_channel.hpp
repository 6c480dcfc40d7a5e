#pragma once
// Derived channels (channel calculations, extract and delete a selection; issues #6 and #9): they
// are made off the session strand and then added to the session's timepoint. When an operand is
// streamed, the result is never held whole. It is written plane slab by plane slab as a raw NRRD
// into the state directory (segment/streamed_channel_calc.hpp), then opened as a streamed channel
// through the NRRD reader. The reader's open pass gives it a range grid and coarse levels.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::io {
class ReadProgress;
}

namespace fluocast::session {

// The file a streamed derived channel reads. It is removed with its last owner unless keep() was
// called (the mask store took it over as the channel's stored copy). The open channel reads it
// through its own descriptor, so removing the name never breaks a channel that is shown.
class DerivedChannelFile {
 public:
  explicit DerivedChannelFile(std::filesystem::path path) : path_(std::move(path)) {}
  ~DerivedChannelFile();
  DerivedChannelFile(const DerivedChannelFile&) = delete;
  DerivedChannelFile& operator=(const DerivedChannelFile&) = delete;
  const std::filesystem::path& path() const { return path_; }
  void keep() { kept_ = true; }

 private:
  std::filesystem::path path_;
  bool kept_ = false;
};

struct DerivedChannel {
  std::shared_ptr<const core::Volume> volume;
  // A streamed channel's coarse levels in Timepoint::levels order (entry l is level l + 1; null
  // where the open pass did not make it); empty for an in-memory channel.
  std::vector<std::shared_ptr<const core::Volume>> levels;
  std::shared_ptr<DerivedChannelFile> file;  // null for an in-memory channel
};

// What a computation sees while it runs off the strand. report(fraction) sends JobProgress and
// returns kCancelled once CancelJob (or the session's end) asked the job to stop.
struct DerivedChannelJob {
  std::uint64_t job_id = 0;
  // Where a result of streamed operands is written (the state directory's, else a temporary one).
  std::filesystem::path target;
  std::function<core::Status(double fraction)> report;
};
using DerivedChannelTask = std::function<core::Result<DerivedChannel>(const DerivedChannelJob&)>;

// Opens the raw NRRD at `path` (one channel, the base's dims) as a streamed channel through
// io::open_dataset. Its coarse levels are the ones `base` has (Timepoint::levels), so the grown
// timepoint keeps a level only where every channel has it. `progress` (optional) counts the open
// pass and cancels it. Errors name no path.
core::Result<DerivedChannel> open_streamed_derived_channel(const std::filesystem::path& path,
                                                           const core::Timepoint& base,
                                                           io::ReadProgress* progress = nullptr);

// `base` grown by `channel`: its channels plus the new one, and its levels where every channel
// has them (a level the new channel lacks is dropped, so the renderer never mixes resolutions).
std::shared_ptr<const core::Timepoint> grow_timepoint(const core::Timepoint& base, const DerivedChannel& channel);

// ---- Derived channels of a time series ----
// Such a channel is kept as its recipe and made again for every timepoint the session shows, so
// every timepoint has the same channel list. A recipe gets the timepoint's earlier channels (the
// dataset's own, then the derived ones before it: a recipe may use a derived channel) and makes
// the new one. Extract and delete capture the selection mask used when they were asked for: a
// selection is spatial, so that one mask applies to each timepoint's operand channel. Recipes run
// on in-memory operands only (streamed time series are refused, selection_handler.cpp).
using DerivedRecipe = std::function<core::Result<core::Volume>(const core::Timepoint& earlier)>;

// `partial` (a timepoint with its dataset's `dataset_channels` channels and maybe the first derived
// ones) completed by the recipes it lacks, in order. A recipe's error is returned as it is.
core::Result<std::shared_ptr<const core::Timepoint>> apply_derived_recipes(
    std::shared_ptr<const core::Timepoint> partial, const std::vector<DerivedRecipe>& recipes, int dataset_channels);

using TimepointReader = std::function<core::Result<std::shared_ptr<const core::Timepoint>>(int t)>;

// The time series as the session shows it: `info` lists the derived channels too, and
// timepoint(t) is `read_base(t)` completed by the recipes. Thread safe: label jobs and movie
// exports read timepoints through it off the strand, so they see the derived channels as well.
std::shared_ptr<core::Dataset> make_derived_series(core::DatasetInfo info, TimepointReader read_base,
                                                   std::vector<DerivedRecipe> recipes, int dataset_channels);

}  // namespace fluocast::session
