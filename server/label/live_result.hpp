#pragma once
// What a live label job hands back to the session (plain data, no GL): per-timepoint labels and
// component tables, the colour table, and the tracks of a tracking run.
#include <cstdint>
#include <vector>

#include "label/components.hpp"
#include "label/label_volume.hpp"
#include "label/palette.hpp"
#include "label/tracking.hpp"

namespace fluocast::label {

struct LiveTracks {
  std::vector<Track> tracks;
  std::vector<TrackPoint> points;  // dataset timepoints
  std::vector<TrackEvent> events;
  bool optimal = true;
};

struct LiveLabelResult {
  bool tracking = false;
  int first_timepoint = 0;
  int last_timepoint = 0;
  std::vector<LabelVolume> labels;         // per timepoint of the range: IDs 1..K (0 = background)
  std::vector<ComponentTable> components;  // per timepoint, intensities from that timepoint
  ColorTable colors;                       // one table for all timepoints (a track keeps its colour)
  std::vector<Rgb8> lookup;                // dense, indexed by ID
  LiveTracks tracks;                       // tracking only
};

struct LiveProgress {
  double fraction = 0.0;
  int timepoint = 0;  // the timepoint being labelled
  bool finished = false;
};

}  // namespace fluocast::label
