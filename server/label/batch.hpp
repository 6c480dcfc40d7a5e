#pragma once
// What the app's batch commands call (issue #8 item 6); parsing lives here so app/ only wires I/O:
//   fluocast brainbow --dataset PATH --channel K [--timepoint T] [--seed S] [--threshold R]
//                     [--preset thesis|cells|tracking] [--pass SPEC]... [--cpu] [--components-csv FILE]
//                     --out labels.tif
//   fluocast track    --dataset PATH --channel K [--first T] [--last T] [--seed S] [--threshold R]
//                     [--preset ...] [--pass SPEC]... [--min-overlap N] [--cpu]
//                     [--events-csv FILE] --out tracks.csv
// SPEC of one pass, fields separated by ':' (FluoRender's knob names, thesis defaults):
//   gradient:sigma=0.5:iterations=200[:size=100]
//   cell:t1=1:k1=0.2:k2=0.7:t3=0:k3=0.4:k4=0.7:iterations=60[:size=60]
//   constant:iterations=N   (plain ID propagation)
// --pass replaces the preset's passes (given in order). Default preset: "thesis" (Fig. 5.7) for
// brainbow, "tracking" (tracking_passes(), whole cells) for track.
#include <functional>
#include <span>
#include <string>
#include <string_view>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "gpu/shader_library.hpp"
#include "label/brainbow.hpp"
#include "label/tracking.hpp"

namespace fluocast::label {

struct BrainbowCommand {
  std::string dataset;
  int channel = 0;
  int timepoint = 0;
  std::string out;             // 32-bit label TIFF, 0 = background, the dataset's voxel size
  std::string components_csv;  // optional: components_csv() of the result
  bool cpu = false;            // force the CPU engine (default: the GL job when a context exists)
  BrainbowParams params;
};

struct TrackCommand {
  std::string dataset;
  int channel = 0;
  int first_timepoint = 0;
  int last_timepoint = -1;  // -1: the dataset's last
  std::string out;          // tracks_csv()
  std::string events_csv;   // optional: track_events_csv()
  bool cpu = false;
  BrainbowParams params;
  TrackParams track;
};

// Arguments after the subcommand name. Unknown options, missing values, bad numbers → kInvalidArgument.
core::Result<BrainbowCommand> parse_brainbow_command(std::span<const std::string_view> args);
core::Result<TrackCommand> parse_track_command(std::span<const std::string_view> args);
// One --pass SPEC.
core::Result<MergePass> parse_pass(std::string_view spec);

// Labels one volume: the GL job when shaders is non-null (call on the GL thread), else the CPU
// engine. on_progress between slices of slice_iterations; false cancels (kCancelled).
core::Result<LabelVolume> brainbow_labels(const core::Volume& volume, const BrainbowParams& params,
                                          gpu::ShaderLibrary* shaders, const ProgressCallback& on_progress = {},
                                          int slice_iterations = 25);

struct DatasetTracks {
  std::vector<Track> tracks;
  std::vector<TrackPoint> points;
  std::vector<TrackEvent> events;
  bool optimal = true;
};
// Brainbow per timepoint of one channel, then ID matching between consecutive timepoints; only two
// label volumes live at a time. on_labels (optional) sees each renamed volume (t, labels), e.g. to
// write it; on_progress reports timepoints done as iterations (false cancels).
core::Result<DatasetTracks> track_dataset(core::Dataset& dataset, int channel, int first_timepoint, int last_timepoint,
                                          const BrainbowParams& params, const TrackParams& track,
                                          gpu::ShaderLibrary* shaders,
                                          const std::function<void(int, const LabelVolume&)>& on_labels = {},
                                          const ProgressCallback& on_progress = {});

}  // namespace fluocast::label
