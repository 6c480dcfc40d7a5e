#include "reference/render/reference_cells.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/common.hpp>

namespace fluocast::reference {

namespace {

double gpu_value(const core::Volume& v, int x, int y, int z, double max_finite) {
  const double raw = v.raw(x, y, z);
  switch (v.type()) {
    case core::DataType::kU8: return raw / 255.0;
    case core::DataType::kU16: return raw / 65535.0;
    case core::DataType::kF32:
      if (std::isnan(raw)) return 0.0;
      if (std::isinf(raw)) return raw > 0 ? max_finite : 0.0;
      return raw;
  }
  return 0.0;
}

}  // namespace

ReferenceCells reference_cells(const core::Volume& volume, int cell_size) {
  ReferenceCells out;
  const glm::ivec3 d = volume.dims();
  out.dims = (d + cell_size - 1) / cell_size;
  const std::size_t n = static_cast<std::size_t>(out.dims.x) * out.dims.y * out.dims.z;
  out.lo.assign(n, std::numeric_limits<double>::infinity());
  out.hi.assign(n, -std::numeric_limits<double>::infinity());
  const double max_finite = std::max(volume.max_value(), 0.0);
  std::size_t i = 0;
  for (int cz = 0; cz < out.dims.z; ++cz)
    for (int cy = 0; cy < out.dims.y; ++cy)
      for (int cx = 0; cx < out.dims.x; ++cx, ++i) {
        const glm::ivec3 c(cx, cy, cz);
        const glm::ivec3 first = c * cell_size;
        const glm::ivec3 last = glm::min((c + 1) * cell_size, d - 1);
        for (int z = first.z; z <= last.z; ++z)
          for (int y = first.y; y <= last.y; ++y)
            for (int x = first.x; x <= last.x; ++x) {
              const double value = gpu_value(volume, x, y, z, max_finite);
              out.lo[i] = std::min(out.lo[i], value);
              out.hi[i] = std::max(out.hi[i], value);
            }
      }
  return out;
}

}  // namespace fluocast::reference
