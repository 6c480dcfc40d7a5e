#include "render/default_scene.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <vector>

namespace fluocast::render {

glm::dvec3 dataset_extent_um(const core::DatasetInfo& info) { return glm::dvec3(info.dims) * info.voxel_size_um; }

core::ClipParams one_slice_clip(int axis, int index, glm::ivec3 dims) {
  core::ClipParams clip;
  axis = std::clamp(axis, 0, 2);
  const int n = std::max(dims[axis], 1);
  index = std::clamp(index, 0, n - 1);
  clip.low[axis] = static_cast<float>(index) / static_cast<float>(n);
  clip.high[axis] = static_cast<float>(index + 1) / static_cast<float>(n);
  return clip;
}

void align_clip_to_view(core::ClipParams& clip, const core::Camera& camera) {
  clip.rotation = glm::normalize(camera.orientation);
}

float noise_floor_threshold(const core::Volume& volume) {
  constexpr int kBins = 4096;
  constexpr std::size_t kMaxSamples = 2u << 20;
  const std::size_t n = volume.voxel_count();
  if (n == 0) return 0.0f;
  const std::size_t stride = std::max<std::size_t>(1, (n + kMaxSamples - 1) / kMaxSamples);
  const double scale = volume.intensity_scale();
  const glm::ivec3 d = volume.dims();
  std::vector<std::uint32_t> histogram(kBins, 0);
  std::size_t count = 0;
  int max_bin = 0;
  const auto add = [&](double normalized) {
    const double v = scale * normalized;
    if (!std::isfinite(v)) return;
    const int bin = std::clamp(static_cast<int>(v * kBins), 0, kBins - 1);
    ++histogram[static_cast<std::size_t>(bin)];
    max_bin = std::max(max_bin, bin);
    ++count;
  };
  if (volume.is_streamed()) {
    // The same samples, read a plane at a time (one read per plane that holds a sample) rather
    // than voxel by voxel: voxel reads of a streamed channel are file reads each.
    const std::size_t plane = static_cast<std::size_t>(d.x) * static_cast<std::size_t>(d.y);
    const std::size_t bpv = core::bytes_per_voxel(volume.type());
    std::vector<std::byte> voxels(plane * bpv);
    for (int z = 0; z < d.z; ++z) {
      const std::size_t lo = static_cast<std::size_t>(z) * plane;
      const std::size_t first = (lo + stride - 1) / stride * stride;
      if (first >= lo + plane) continue;
      if (!volume.read_box({0, 0, z}, {d.x, d.y, 1}, voxels)) continue;  // a failed read adds nothing
      for (std::size_t i = first; i < lo + plane; i += stride) {
        const std::byte* at = voxels.data() + (i - lo) * bpv;
        switch (volume.type()) {
          case core::DataType::kU8: add(static_cast<double>(static_cast<std::uint8_t>(*at)) / 255.0); break;
          case core::DataType::kU16: {
            std::uint16_t v;
            std::memcpy(&v, at, sizeof v);
            add(v / 65535.0);
            break;
          }
          case core::DataType::kF32: {
            float v;
            std::memcpy(&v, at, sizeof v);
            add(v);
            break;
          }
        }
      }
    }
  } else {
    for (std::size_t i = 0; i < n; i += stride) {
      const int x = static_cast<int>(i % static_cast<std::size_t>(d.x));
      const int y = static_cast<int>((i / static_cast<std::size_t>(d.x)) % static_cast<std::size_t>(d.y));
      const int z = static_cast<int>(i / (static_cast<std::size_t>(d.x) * static_cast<std::size_t>(d.y)));
      add(volume.normalized(x, y, z));
    }
  }
  if (count == 0) return 0.0f;
  auto bin_at_rank = [&](const std::vector<std::uint32_t>& h, std::size_t rank) {
    std::size_t seen = 0;
    for (int b = 0; b < kBins; ++b) {
      seen += h[static_cast<std::size_t>(b)];
      if (seen > rank) return b;
    }
    return kBins - 1;
  };
  const int median = bin_at_rank(histogram, count / 2);
  std::vector<std::uint32_t> deviation(kBins, 0);
  for (int b = 0; b < kBins; ++b) deviation[static_cast<std::size_t>(std::abs(b - median))] += histogram[static_cast<std::size_t>(b)];
  const int mad = bin_at_rank(deviation, count / 2);
  const double sigma = 1.4826 * (mad + 0.5) / kBins;  // at least half a bin
  const double low = (median + 0.5) / kBins + 4.0 * sigma;
  if (low >= static_cast<double>(max_bin) / kBins) return 0.0f;  // would hide the whole channel
  return static_cast<float>(std::min(low, 0.5));
}

void apply_noise_floor_thresholds(core::Scene& scene, const core::Timepoint& timepoint) {
  for (std::size_t c = 0; c < scene.channels.size() && c < timepoint.channels.size(); ++c) {
    if (timepoint.channels[c] == nullptr) continue;
    auto& p = scene.channels[c];
    p.low_threshold = std::min(noise_floor_threshold(*timepoint.channels[c]), p.high_threshold);
  }
}

core::Scene make_default_scene(const core::DatasetInfo& info, double aspect, core::StandardView view,
                               core::Projection projection) {
  core::Scene scene;
  scene.channels.resize(static_cast<std::size_t>(info.channel_count));
  for (int c = 0; c < info.channel_count; ++c) {
    auto& params = scene.channels[static_cast<std::size_t>(c)];
    params.color = c < static_cast<int>(info.channels.size()) ? info.channels[static_cast<std::size_t>(c)].color
                                                              : core::default_channel_color(c, info.channel_count);
  }
  scene.view.camera = core::standard_camera(view, dataset_extent_um(info), aspect, projection);
  return scene;
}

}  // namespace fluocast::render
