#include "reference_label.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <numeric>

#include "label/noise.hpp"

namespace fluocast::label::reference {
namespace {

int clampi(int v, int n) { return std::clamp(v, 0, n - 1); }

}  // namespace

std::vector<double> measure(std::span<const float> v, glm::ivec3 d, const MeasureParams& p) {
  auto at = [&](int x, int y, int z) -> double {
    return v[(std::size_t(clampi(z, d.z)) * d.y + clampi(y, d.y)) * d.x + clampi(x, d.x)];
  };
  auto grad = [&](int x, int y, int z) {
    x = clampi(x, d.x);
    y = clampi(y, d.y);
    z = clampi(z, d.z);
    return glm::dvec3((at(x + 1, y, z) - at(x - 1, y, z)) / 2, (at(x, y + 1, z) - at(x, y - 1, z)) / 2,
                      (at(x, y, z + 1) - at(x, y, z - 1)) / 2);
  };
  std::vector<double> m(v.size(), 1.0);
  std::size_t i = 0;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x, ++i) {
        const glm::dvec3 g = grad(x, y, z);
        const double gm = std::sqrt(g.x * g.x + g.y * g.y + g.z * g.z);
        if (p.kind == MeasureKind::kConstant) continue;
        if (p.kind == MeasureKind::kGradient) {
          m[i] = std::exp(-gm * gm / (double(p.sigma) * p.sigma));
          continue;
        }
        std::vector<double> values;
        std::vector<glm::dvec3> grads;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -2; dy <= 2; ++dy)
            for (int dx = -2; dx <= 2; ++dx) {
              const double e = (dx / 2.5) * (dx / 2.5) + (dy / 2.5) * (dy / 2.5) + (dz / 1.5) * (dz / 1.5);
              if (e > 1.0) continue;
              values.push_back(at(x + dx, y + dy, z + dz));
              grads.push_back(grad(x + dx, y + dy, z + dz));
            }
        const double n = double(values.size());
        const double mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
        double dev = 0.0;
        for (double s : values) dev += std::fabs(s - mean);
        dev /= n;
        glm::dvec3 sum(0.0);
        for (auto& gk : grads) sum += gk;
        const double len = std::sqrt(sum.x * sum.x + sum.y * sum.y + sum.z * sum.z);
        const glm::dvec3 dir = len > 1e-12 ? sum / len : glm::dvec3(0.0);
        double gvar = 0.0;
        for (auto& gk : grads) {
          const double mag = std::sqrt(gk.x * gk.x + gk.y * gk.y + gk.z * gk.z);
          if (mag > 0.0) gvar += mag * (1.0 - (dir.x * gk.x + dir.y * gk.y + dir.z * gk.z) / mag);
        }
        gvar /= n;
        const auto& c = p.cell;
        const double value = at(x, y, z);
        const double m1 = value < c.t1 ? std::exp(-(value - c.t1) * (value - c.t1) / (double(c.k1) * c.k1)) : 1.0;
        const double m2 = std::exp(-dev * dev / (double(c.k2) * c.k2));
        const double m3 = gm < c.t3 ? 1.0 : std::exp(-(gm - c.t3) * (gm - c.t3) / (double(c.k3) * c.k3));
        const double m4 = std::exp(-gvar * gvar / (double(c.k4) * c.k4));
        m[i] = m1 * m2 * m3 * m4;
      }
  return m;
}

LabelVolume merge_iteration(const LabelVolume& ids, std::span<const float> measure,
                            const std::map<std::uint32_t, std::uint64_t>& sizes, std::uint64_t size_limit,
                            std::uint32_t seed, std::uint32_t iteration) {
  const glm::ivec3 d = ids.dims;
  const bool constrained = size_limit > 0;
  auto large = [&](std::uint32_t id) { return constrained && sizes.at(id) > size_limit; };
  LabelVolume out = ids;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x) {
        const std::uint32_t own = ids.at(x, y, z);
        if (own == 0 || large(own)) continue;
        if (!(measure[ids.index(x, y, z)] > noise4(x, y, z, iteration, seed))) continue;
        std::uint32_t best = own;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int nx = x + dx, ny = y + dy, nz = z + dz;
              if (nx < 0 || ny < 0 || nz < 0 || nx >= d.x || ny >= d.y || nz >= d.z) continue;
              const std::uint32_t id = ids.at(nx, ny, nz);
              if (id == 0) continue;
              // Rank: (large, id) lexicographically.
              if (std::make_pair(large(id), id) > std::make_pair(large(best), best)) best = id;
            }
        out.ids[out.index(x, y, z)] = best;
      }
  return out;
}

std::map<std::uint32_t, std::uint64_t> id_sizes(const LabelVolume& ids) {
  std::map<std::uint32_t, std::uint64_t> sizes;
  for (auto id : ids.ids)
    if (id != 0) ++sizes[id];
  return sizes;
}

LabelVolume flood_fill_components(const LabelVolume& input, int connectivity) {
  const glm::ivec3 d = input.dims;
  LabelVolume out(d, input.spacing_um);
  std::uint32_t next = 1;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x) {
        const std::size_t s = input.index(x, y, z);
        if (input.ids[s] == 0 || out.ids[s] != 0) continue;
        const std::uint32_t id = next++;
        std::deque<glm::ivec3> queue{{x, y, z}};
        out.ids[s] = id;
        while (!queue.empty()) {
          const glm::ivec3 p = queue.front();
          queue.pop_front();
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                const int manhattan = std::abs(dx) + std::abs(dy) + std::abs(dz);
                if (manhattan == 0 || (connectivity == 6 && manhattan != 1)) continue;
                const glm::ivec3 q = p + glm::ivec3(dx, dy, dz);
                if (q.x < 0 || q.y < 0 || q.z < 0 || q.x >= d.x || q.y >= d.y || q.z >= d.z) continue;
                const std::size_t j = input.index(q.x, q.y, q.z);
                if (input.ids[j] == 0 || out.ids[j] != 0) continue;
                out.ids[j] = id;
                queue.push_back(q);
              }
        }
      }
  return out;
}

LabelVolume union_find_components(const LabelVolume& input) {
  const glm::ivec3 d = input.dims;
  std::vector<std::uint32_t> parent(input.voxel_count());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x) {
        const std::uint32_t i = static_cast<std::uint32_t>(input.index(x, y, z));
        if (input.ids[i] == 0) continue;
        for (int dz = -1; dz <= 0; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              if (dz == 0 && (dy > 0 || (dy == 0 && dx >= 0))) continue;
              const int nx = x + dx, ny = y + dy, nz = z + dz;
              if (nx < 0 || ny < 0 || nz < 0 || nx >= d.x || ny >= d.y) continue;
              const std::uint32_t j = static_cast<std::uint32_t>(input.index(nx, ny, nz));
              if (input.ids[j] == 0) continue;
              const std::uint32_t a = find(i), b = find(j);
              if (a != b) parent[std::max(a, b)] = std::min(a, b);
            }
      }
  LabelVolume out(d, input.spacing_um);
  std::map<std::uint32_t, std::uint32_t> ids;
  for (std::size_t i = 0; i < out.ids.size(); ++i) {
    if (input.ids[i] == 0) continue;
    auto [it, ins] = ids.try_emplace(find(static_cast<std::uint32_t>(i)), static_cast<std::uint32_t>(ids.size() + 1));
    out.ids[i] = it->second;
  }
  return out;
}

namespace {
std::uint64_t search(const std::vector<std::uint32_t>& from, std::size_t k, std::vector<std::uint32_t>& used_to,
                     const std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint64_t>& w) {
  if (k == from.size()) return 0;
  std::uint64_t best = search(from, k + 1, used_to, w);  // from[k] unmatched
  for (const auto& [key, weight] : w) {
    if (key.first != from[k]) continue;
    if (std::find(used_to.begin(), used_to.end(), key.second) != used_to.end()) continue;
    used_to.push_back(key.second);
    best = std::max(best, weight + search(from, k + 1, used_to, w));
    used_to.pop_back();
  }
  return best;
}
}  // namespace

std::uint64_t brute_force_matching_weight(std::span<const OverlapEdge> edges) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint64_t> w;
  std::vector<std::uint32_t> from;
  for (const auto& e : edges) {
    w[{e.from_id, e.to_id}] += e.voxels;
    from.push_back(e.from_id);
  }
  std::sort(from.begin(), from.end());
  from.erase(std::unique(from.begin(), from.end()), from.end());
  std::vector<std::uint32_t> used;
  return search(from, 0, used, w);
}

}  // namespace fluocast::label::reference
