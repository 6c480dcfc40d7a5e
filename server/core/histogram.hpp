#pragma once
// SPEC §2 histogram of one channel: how many voxels have each transfer-function input
// x = intensity_scale * stored value (the x the threshold sliders act on), in 256 equal bins over
// [0, 1]. Plain CPU code; the session computes it off its strand, once per timepoint.
#include <array>
#include <cstdint>

#include "core/volume.hpp"

namespace fluocast::core {

inline constexpr int kHistogramBins = 256;

struct ChannelHistogram {
  std::array<std::uint64_t, kHistogramBins> counts{};  // bin i: x in [i/256, (i+1)/256); x = 1 in the last
  double data_min = 0.0;                               // stored units (finite values for f32)
  double data_max = 0.0;
  std::uint64_t voxels = 0;
};

// The bin of x; values outside [0, 1] (and NaN) land in the end bins.
int histogram_bin(double x);

// Voxels are mapped like the renderer maps them (normalized stored value, times the float
// intensity_scale, clamped; float NaN and -Inf count as 0, +Inf as the largest finite value).
// u8/u16 go through a per-value table, so the cost is one pass over the voxels. A streamed volume
// is read in bounded boxes of rows through its source (no counts when a read fails).
ChannelHistogram compute_histogram(const Volume& volume);

}  // namespace fluocast::core
