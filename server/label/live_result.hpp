#pragma once
// What a live label job hands back to the session (plain data, no GL): per-timepoint labels and
// component tables, the colour table, and the tracks of a tracking run.
#include <cstdint>
#include <memory>
#include <vector>

#include "label/components.hpp"
#include "label/label_volume.hpp"
#include "label/palette.hpp"
#include "label/tracking.hpp"

namespace fluocast::render {
class HostLabelIds;  // render/host_label_ids.hpp
}

namespace fluocast::label {

struct LiveTracks {
  std::vector<Track> tracks;
  std::vector<TrackPoint> points;  // dataset timepoints
  std::vector<TrackEvent> events;
  bool optimal = true;
};

enum class ComponentsOf : std::uint8_t { kNone, kSelection };

struct LiveLabelResult {
  bool tracking = false;
  int first_timepoint = 0;
  int last_timepoint = 0;
  std::vector<LabelVolume> labels;         // per timepoint of the range: IDs 1..K (0 = background)
  std::vector<ComponentTable> components;  // per timepoint, intensities from that timepoint
  ColorTable colors;                       // one table for all timepoints (a track keeps its colour)
  std::vector<Rgb8> lookup;                // dense, indexed by ID
  LiveTracks tracks;                       // tracking only
  // Components of a selection instead of Brainbow/tracking (issue #9 p5). On a streamed channel
  // the labels of the one timepoint are kept sparse (the labelled bricks only) here instead of in
  // `labels`.
  ComponentsOf components_of = ComponentsOf::kNone;
  bool six_connected = false;
  std::shared_ptr<const render::HostLabelIds> sparse_labels;
  // Tracking that cannot hold whole label volumes (a channel streamed from disk or over the GPU
  // budget, issue #9 p5): every timepoint's renamed IDs, sparse, instead of `labels` (each
  // timepoint labelled by Synthetic Brainbow, in tiles where it does not fit whole).
  std::vector<std::shared_ptr<const render::HostLabelIds>> sparse_series;
  // Brainbow labelled tile by tile (label/tiled_brainbow.hpp: a channel streamed from disk, or
  // over the GPU budget): a Brainbow set whose one timepoint's IDs are `sparse_labels`.
  bool in_tiles = false;
};

struct LiveProgress {
  double fraction = 0.0;
  int timepoint = 0;  // the timepoint being labelled
  bool finished = false;
};

}  // namespace fluocast::label
