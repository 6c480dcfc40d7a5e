#include "core/histogram.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace fluocast::core {

int histogram_bin(double x) {
  if (!(x > 0.0)) return 0;  // NaN lands in bin 0 as well
  return std::min(kHistogramBins - 1, static_cast<int>(x * kHistogramBins));
}

namespace {

// Integer voxels: count each stored value once, then map the value table to bins.
template <typename T>
void count_integers(const Volume& volume, double storage_max, ChannelHistogram& out) {
  std::vector<std::uint64_t> per_value(static_cast<std::size_t>(storage_max) + 1, 0);
  for (T v : volume.as<T>()) ++per_value[v];
  const float scale = static_cast<float>(volume.intensity_scale());  // the GPU gets a float
  for (std::size_t v = 0; v < per_value.size(); ++v) {
    if (per_value[v] == 0) continue;
    const double x = std::clamp(static_cast<double>(scale) * (static_cast<double>(v) / storage_max), 0.0, 1.0);
    out.counts[histogram_bin(x)] += per_value[v];
  }
}

void count_floats(const Volume& volume, ChannelHistogram& out) {
  const float scale = static_cast<float>(volume.intensity_scale());
  const double largest = std::max(volume.max_value(), 0.0);
  for (float v : volume.as<float>()) {
    double stored = v;
    if (!std::isfinite(stored)) stored = (std::isnan(stored) || stored < 0.0) ? 0.0 : largest;
    out.counts[histogram_bin(std::clamp(static_cast<double>(scale) * stored, 0.0, 1.0))]++;
  }
}

}  // namespace

ChannelHistogram compute_histogram(const Volume& volume) {
  ChannelHistogram out;
  out.voxels = volume.voxel_count();
  out.data_min = volume.min_value();
  out.data_max = volume.max_value();
  if (volume.byte_size() != volume.voxel_count() * bytes_per_voxel(volume.type())) return out;  // no data
  switch (volume.type()) {
    case DataType::kU8: count_integers<std::uint8_t>(volume, 255.0, out); break;
    case DataType::kU16: count_integers<std::uint16_t>(volume, 65535.0, out); break;
    case DataType::kF32: count_floats(volume, out); break;
  }
  return out;
}

}  // namespace fluocast::core
