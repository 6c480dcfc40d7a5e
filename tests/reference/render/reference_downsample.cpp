#include "reference/render/reference_downsample.hpp"

#include <cmath>

namespace fluocast::reference {

ReferenceLevel reference_downsample(const core::Volume& volume, glm::ivec3 factor) {
  const glm::ivec3 in = volume.dims();
  ReferenceLevel out;
  for (int a = 0; a < 3; ++a) out.dims[a] = in[a] / factor[a] + (in[a] % factor[a] != 0 ? 1 : 0);
  for (int a = 0; a < 3; ++a) out.spacing_um[a] = in[a] * volume.spacing_um()[a] / out.dims[a];
  const std::size_t cells = static_cast<std::size_t>(out.dims.x) * out.dims.y * out.dims.z;
  std::vector<double> sum(cells, 0.0);
  std::vector<int> count(cells, 0);
  for (int z = 0; z < in.z; ++z)
    for (int y = 0; y < in.y; ++y)
      for (int x = 0; x < in.x; ++x) {
        const double v = volume.raw(x, y, z);
        if (!std::isfinite(v)) continue;
        const std::size_t cell = (static_cast<std::size_t>(z / factor.z) * out.dims.y + y / factor.y) * out.dims.x + x / factor.x;
        sum[cell] += v;
        count[cell] += 1;
      }
  out.values.resize(cells);
  for (std::size_t i = 0; i < cells; ++i) {
    const double mean = count[i] ? sum[i] / count[i] : 0.0;
    out.values[i] = volume.type() == core::DataType::kF32 ? static_cast<double>(static_cast<float>(mean)) : std::round(mean);
  }
  return out;
}

}  // namespace fluocast::reference
