#include "core/histogram.hpp"

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

namespace fluocast::core {

int histogram_bin(double x) {
  if (!(x > 0.0)) return 0;  // NaN lands in bin 0 as well
  return std::min(kHistogramBins - 1, static_cast<int>(x * kHistogramBins));
}

namespace {

// Integer voxels: count each stored value once, then map the value table to bins.
template <typename T>
void count_values(std::span<const T> values, std::vector<std::uint64_t>& per_value) {
  for (T v : values) ++per_value[v];
}

template <typename T>
void count_integers(const Volume& volume, double storage_max, ChannelHistogram& out,
                    const std::vector<std::uint64_t>* streamed = nullptr) {
  std::vector<std::uint64_t> per_value;
  if (streamed) {
    per_value = *streamed;
  } else {
    per_value.assign(static_cast<std::size_t>(storage_max) + 1, 0);
    count_values(volume.as<const T>(), per_value);
  }
  const float scale = static_cast<float>(volume.intensity_scale());  // the GPU gets a float
  for (std::size_t v = 0; v < per_value.size(); ++v) {
    if (per_value[v] == 0) continue;
    const double x = std::clamp(static_cast<double>(scale) * (static_cast<double>(v) / storage_max), 0.0, 1.0);
    out.counts[histogram_bin(x)] += per_value[v];
  }
}

void count_floats(const Volume& volume, std::span<const float> values, ChannelHistogram& out) {
  const float scale = static_cast<float>(volume.intensity_scale());
  const double largest = std::max(volume.max_value(), 0.0);
  for (float v : values) {
    double stored = v;
    if (!std::isfinite(stored)) stored = (std::isnan(stored) || stored < 0.0) ? 0.0 : largest;
    out.counts[histogram_bin(std::clamp(static_cast<double>(scale) * stored, 0.0, 1.0))]++;
  }
}

// A streamed volume: one pass in boxes of whole rows (at most kStreamBytes, at least one row),
// so memory stays bounded whatever the channel's size.
constexpr std::size_t kStreamBytes = std::size_t{8} << 20;

Status stream_histogram(const Volume& volume, ChannelHistogram& out) {
  const glm::ivec3 dims = volume.dims();
  const std::size_t bpv = bytes_per_voxel(volume.type());
  const std::size_t row = static_cast<std::size_t>(dims.x) * bpv;
  const int rows = static_cast<int>(std::clamp<std::size_t>(kStreamBytes / std::max<std::size_t>(row, 1), 1, static_cast<std::size_t>(dims.y)));
  const std::size_t table = volume.type() == DataType::kU8 ? 256 : volume.type() == DataType::kU16 ? 65536 : 0;
  std::vector<std::uint64_t> per_value(table, 0);
  std::vector<std::byte> box;
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; y += rows) {
      const glm::ivec3 size(dims.x, std::min(rows, dims.y - y), 1);
      box.resize(row * static_cast<std::size_t>(size.y));
      if (auto s = volume.read_box({0, y, z}, size, box); !s) return s;
      switch (volume.type()) {
        case DataType::kU8: count_values(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(box.data()), box.size()), per_value); break;
        case DataType::kU16: count_values(std::span<const std::uint16_t>(reinterpret_cast<const std::uint16_t*>(box.data()), box.size() / 2), per_value); break;
        case DataType::kF32: count_floats(volume, std::span<const float>(reinterpret_cast<const float*>(box.data()), box.size() / 4), out); break;
      }
    }
  if (volume.type() == DataType::kU8) count_integers<std::uint8_t>(volume, 255.0, out, &per_value);
  if (volume.type() == DataType::kU16) count_integers<std::uint16_t>(volume, 65535.0, out, &per_value);
  return {};
}

}  // namespace

ChannelHistogram compute_histogram(const Volume& volume) {
  ChannelHistogram out;
  out.voxels = volume.voxel_count();
  out.data_min = volume.min_value();
  out.data_max = volume.max_value();
  if (volume.is_streamed()) {
    // A read that fails leaves no counts (as for a volume without data); frames report the error.
    if (!stream_histogram(volume, out)) out.counts.fill(0);
    return out;
  }
  if (volume.byte_size() != volume.voxel_count() * bytes_per_voxel(volume.type())) return out;  // no data
  switch (volume.type()) {
    case DataType::kU8: count_integers<std::uint8_t>(volume, 255.0, out); break;
    case DataType::kU16: count_integers<std::uint16_t>(volume, 65535.0, out); break;
    case DataType::kF32: count_floats(volume, volume.as<const float>(), out); break;
  }
  return out;
}

}  // namespace fluocast::core
