#include "label/feature_measure.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "label/label_volume.hpp"

namespace fluocast::label {
namespace {

core::Status positive(float v, const char* name) {
  if (!std::isfinite(v) || v <= 0.0f) {
    return core::make_error(core::ErrorCode::kInvalidArgument, std::string(name) + " must be a positive number");
  }
  return {};
}
core::Status finite(float v, const char* name) {
  if (!std::isfinite(v)) return core::make_error(core::ErrorCode::kInvalidArgument, std::string(name) + " must be finite");
  return {};
}

std::array<glm::ivec3, 39> make_stencil() {
  std::array<glm::ivec3, 39> out{};
  std::size_t n = 0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -2; dy <= 2; ++dy)
      for (int dx = -2; dx <= 2; ++dx)
        if (36 * dx * dx + 36 * dy * dy + 100 * dz * dz <= 225) out[n++] = {dx, dy, dz};
  return out;
}
const std::array<glm::ivec3, 39> kStencil = make_stencil();

inline int clampi(int v, int hi) { return std::clamp(v, 0, hi - 1); }

}  // namespace

core::Status validate(const MeasureParams& p) {
  switch (p.kind) {
    case MeasureKind::kConstant: return {};
    case MeasureKind::kGradient: return positive(p.sigma, "sigma");
    case MeasureKind::kCell: {
      for (auto s : {finite(p.cell.t1, "t1"), positive(p.cell.k1, "k1"), positive(p.cell.k2, "k2"),
                     finite(p.cell.t3, "t3"), positive(p.cell.k3, "k3"), positive(p.cell.k4, "k4")}) {
        if (!s) return s;
      }
      return {};
    }
  }
  return core::make_error(core::ErrorCode::kInvalidArgument, "unknown measure kind");
}

std::span<const glm::ivec3> cell_stencil() { return kStencil; }

std::vector<float> gradients(std::span<const float> v, glm::ivec3 d) {
  std::vector<float> g(v.size() * 3);
  auto at = [&](int x, int y, int z) {
    return v[(static_cast<std::size_t>(z) * d.y + y) * d.x + x];
  };
  std::size_t i = 0;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x, ++i) {
        g[3 * i + 0] = (at(clampi(x + 1, d.x), y, z) - at(clampi(x - 1, d.x), y, z)) * 0.5f;
        g[3 * i + 1] = (at(x, clampi(y + 1, d.y), z) - at(x, clampi(y - 1, d.y), z)) * 0.5f;
        g[3 * i + 2] = (at(x, y, clampi(z + 1, d.z)) - at(x, y, clampi(z - 1, d.z))) * 0.5f;
      }
  return g;
}

core::Result<std::vector<float>> compute_measure(std::span<const float> v, glm::ivec3 d, const MeasureParams& p) {
  if (auto s = validate(p); !s) return s.error();
  if (d.x <= 0 || d.y <= 0 || d.z <= 0 || v.size() != LabelVolume::voxel_count_of(d)) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "measure: intensity size does not match dims");
  }
  std::vector<float> m(v.size(), 1.0f);
  if (p.kind == MeasureKind::kConstant) return m;
  const std::vector<float> g = gradients(v, d);
  auto magnitude = [&](std::size_t i) {
    return std::sqrt(g[3 * i] * g[3 * i] + g[3 * i + 1] * g[3 * i + 1] + g[3 * i + 2] * g[3 * i + 2]);
  };
  if (p.kind == MeasureKind::kGradient) {
    const float inv_s2 = 1.0f / (p.sigma * p.sigma);
    for (std::size_t i = 0; i < v.size(); ++i) {
      const float g2 = g[3 * i] * g[3 * i] + g[3 * i + 1] * g[3 * i + 1] + g[3 * i + 2] * g[3 * i + 2];
      m[i] = std::exp(-g2 * inv_s2);
    }
    return m;
  }
  const CellMeasureParams& c = p.cell;
  const float n = static_cast<float>(kStencil.size());
  std::array<std::size_t, 39> nb{};
  std::size_t i = 0;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x, ++i) {
        float sum_v = 0.0f;
        glm::vec3 sum_g{0.0f};
        for (std::size_t k = 0; k < kStencil.size(); ++k) {
          const glm::ivec3 o = kStencil[k];
          nb[k] = (static_cast<std::size_t>(clampi(z + o.z, d.z)) * d.y + clampi(y + o.y, d.y)) * d.x + clampi(x + o.x, d.x);
          sum_v += v[nb[k]];
          sum_g += glm::vec3(g[3 * nb[k]], g[3 * nb[k] + 1], g[3 * nb[k] + 2]);
        }
        const float mean_v = sum_v / n;
        const float avg_len = std::sqrt(sum_g.x * sum_g.x + sum_g.y * sum_g.y + sum_g.z * sum_g.z);
        const glm::vec3 avg_dir = avg_len > 1e-12f ? sum_g / avg_len : glm::vec3(0.0f);
        float dev = 0.0f;
        float gvar = 0.0f;
        for (std::size_t k = 0; k < kStencil.size(); ++k) {
          dev += std::fabs(v[nb[k]] - mean_v);
          const glm::vec3 gk(g[3 * nb[k]], g[3 * nb[k] + 1], g[3 * nb[k] + 2]);
          const float mag = magnitude(nb[k]);
          if (mag > 0.0f) {
            const float dot = (avg_dir.x * gk.x + avg_dir.y * gk.y + avg_dir.z * gk.z) / mag;
            gvar += mag * (1.0f - dot);  // (1 − cos): 0 where gradients agree, up to 2 between cells
          }
        }
        dev /= n;
        gvar /= n;
        const float value = v[i];
        const float gm = magnitude(i);
        const float m1 = value < c.t1 ? std::exp(-(value - c.t1) * (value - c.t1) / (c.k1 * c.k1)) : 1.0f;
        const float m2 = std::exp(-dev * dev / (c.k2 * c.k2));
        const float m3 = gm < c.t3 ? 1.0f : std::exp(-(gm - c.t3) * (gm - c.t3) / (c.k3 * c.k3));
        const float m4 = std::exp(-gvar * gvar / (c.k4 * c.k4));
        m[i] = m1 * m2 * m3 * m4;
      }
  return m;
}

}  // namespace fluocast::label
