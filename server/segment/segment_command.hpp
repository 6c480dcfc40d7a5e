#pragma once
// Arguments of the batch command (issue #6 item 7), parsed here so app/ only wires I/O:
//   fluocast segment --dataset PATH --channel K --seed x,y,z [--seed …] [--threshold T]
//                    [--falloff F] [--edge-falloff F] [--iterations N] [--timepoint T] --out mask.tif
// app/ then opens the dataset (io/), calls grow_selection_from_seeds() on a gpu::EglContext
// thread and writes SeedGrowthOutcome::mask as an 8-bit TIFF with the dataset's voxel size.
#include <span>
#include <string>
#include <string_view>

#include "core/result.hpp"
#include "segment/brush_engine.hpp"

namespace fluocast::segment {

struct SegmentCommand {
  std::string dataset;
  int channel = 0;
  int timepoint = 0;
  std::string out;
  SeedGrowthRequest request;  // seeds and brush knobs; iterations default 100 for batch growth
};

inline constexpr int kDefaultBatchIterations = 100;

// Arguments after "segment". Unknown options, missing values, bad numbers → kInvalidArgument.
core::Result<SegmentCommand> parse_segment_command(std::span<const std::string_view> args);

}  // namespace fluocast::segment
