#include "label/components.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <unordered_map>

#include <glm/common.hpp>

namespace fluocast::label {
namespace {

// Union-find over voxel indices with path halving; the root is the smallest index in the set.
class DisjointSets {
 public:
  explicit DisjointSets(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), std::size_t{0}); }
  std::size_t find(std::size_t i) {
    while (parent_[i] != i) {
      parent_[i] = parent_[parent_[i]];
      i = parent_[i];
    }
    return i;
  }
  void unite(std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) parent_[b] = a; else parent_[a] = b;
  }

 private:
  std::vector<std::size_t> parent_;
};

}  // namespace

core::Result<LabelVolume> threshold_mask(const core::Volume& volume, float threshold) {
  if (!std::isfinite(threshold) || threshold < 0.0f || threshold > 1.0f) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "threshold must be in [0, 1]");
  }
  auto intensity = normalized_intensity(volume);
  if (!intensity) return intensity.error();
  LabelVolume mask(volume.dims(), volume.spacing_um());
  for (std::size_t i = 0; i < mask.ids.size(); ++i) mask.ids[i] = (*intensity)[i] >= threshold ? 1u : 0u;
  return mask;
}

core::Result<LabelVolume> connected_components(const LabelVolume& input, Connectivity connectivity, bool split_by_id) {
  if (auto s = validate(input); !s) return s.error();
  const glm::ivec3 d = input.dims;
  DisjointSets sets(input.voxel_count());
  auto connects = [&](std::uint32_t a, std::uint32_t b) { return b != 0 && (!split_by_id || a == b); };
  // Only the "backward" half of the neighbourhood: each pair is visited once.
  std::vector<glm::ivec3> backward;
  for (int dz = -1; dz <= 0; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (dz == 0 && (dy > 0 || (dy == 0 && dx >= 0))) continue;
        const int manhattan = std::abs(dx) + std::abs(dy) + std::abs(dz);
        if (connectivity == Connectivity::k6 && manhattan != 1) continue;
        backward.push_back({dx, dy, dz});
      }
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x) {
        const std::size_t i = input.index(x, y, z);
        const std::uint32_t id = input.ids[i];
        if (id == 0) continue;
        for (const glm::ivec3 o : backward) {
          const int nx = x + o.x, ny = y + o.y, nz = z + o.z;
          if (nx < 0 || ny < 0 || nz < 0 || nx >= d.x || ny >= d.y) continue;
          const std::size_t j = input.index(nx, ny, nz);
          if (connects(id, input.ids[j])) sets.unite(i, j);
        }
      }
  LabelVolume out(d, input.spacing_um);
  std::unordered_map<std::size_t, std::uint32_t> root_ids;
  std::uint32_t next = 1;
  for (std::size_t i = 0; i < input.ids.size(); ++i) {
    if (input.ids[i] == 0) continue;
    const std::size_t root = sets.find(i);
    auto [it, inserted] = root_ids.try_emplace(root, next);
    if (inserted) ++next;
    out.ids[i] = it->second;
  }
  return out;
}

LabelVolume compact_ids(const LabelVolume& labels) {
  LabelVolume out(labels.dims, labels.spacing_um);
  std::unordered_map<std::uint32_t, std::uint32_t> remap;
  std::uint32_t next = 1;
  for (std::size_t i = 0; i < labels.ids.size(); ++i) {
    const std::uint32_t id = labels.ids[i];
    if (id == 0) continue;
    auto [it, inserted] = remap.try_emplace(id, next);
    if (inserted) ++next;
    out.ids[i] = it->second;
  }
  return out;
}

const ComponentStats* ComponentTable::find(std::uint32_t id) const {
  auto it = std::lower_bound(components.begin(), components.end(), id,
                             [](const ComponentStats& c, std::uint32_t v) { return c.id < v; });
  return it != components.end() && it->id == id ? &*it : nullptr;
}

void ComponentSums::add(glm::ivec3 voxel, double intensity) {
  add(voxel);
  if (!std::isfinite(intensity)) intensity = 0.0;
  sum_i += intensity;
  min_i = std::min(min_i, intensity);
  max_i = std::max(max_i, intensity);
}

void ComponentSums::merge(const ComponentSums& other) {
  voxels += other.voxels;
  sum += other.sum;
  lo = glm::min(lo, other.lo);
  hi = glm::max(hi, other.hi);
  sum_i += other.sum_i;
  min_i = std::min(min_i, other.min_i);
  max_i = std::max(max_i, other.max_i);
}

ComponentStats ComponentSums::stats(std::uint32_t id, glm::dvec3 spacing_um, bool with_intensity) const {
  ComponentStats c;
  c.id = id;
  c.voxels = voxels;
  c.volume_um3 = static_cast<double>(voxels) * (spacing_um.x * spacing_um.y * spacing_um.z);
  c.centroid_um = (sum / static_cast<double>(voxels) + 0.5) * spacing_um;
  c.bbox_min = lo;
  c.bbox_max = hi;
  if (with_intensity) {
    c.mean_intensity = sum_i / static_cast<double>(voxels);
    c.min_intensity = min_i;
    c.max_intensity = max_i;
  }
  return c;
}

core::Result<ComponentTable> analyze_components(const LabelVolume& labels, const core::Volume* intensity) {
  if (auto s = validate(labels); !s) return s.error();
  if (intensity != nullptr) {
    if (auto s = validate_volume(*intensity); !s) return s.error();
    if (intensity->dims() != labels.dims) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "intensity volume and labels differ in size");
    }
  }
  std::unordered_map<std::uint32_t, ComponentSums> acc;
  const glm::ivec3 d = labels.dims;
  ComponentTable table;
  std::size_t i = 0;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x, ++i) {
        const std::uint32_t id = labels.ids[i];
        if (id == 0) continue;
        if (intensity != nullptr) {
          acc[id].add({x, y, z}, intensity->raw(x, y, z));
        } else {
          acc[id].add({x, y, z});
        }
        ++table.foreground_voxels;
      }
  table.components.reserve(acc.size());
  for (const auto& [id, a] : acc) table.components.push_back(a.stats(id, labels.spacing_um, intensity != nullptr));
  std::sort(table.components.begin(), table.components.end(),
            [](const ComponentStats& a, const ComponentStats& b) { return a.id < b.id; });
  return table;
}

std::string components_csv(const ComponentTable& table) {
  std::string out =
      "id,voxels,volume_um3,centroid_x_um,centroid_y_um,centroid_z_um,bbox_min_x,bbox_min_y,bbox_min_z,"
      "bbox_max_x,bbox_max_y,bbox_max_z,mean_intensity,min_intensity,max_intensity\n";
  char line[512];
  for (const auto& c : table.components) {
    std::snprintf(line, sizeof line, "%u,%llu,%.6g,%.4f,%.4f,%.4f,%d,%d,%d,%d,%d,%d,%.6g,%.6g,%.6g\n", c.id,
                  static_cast<unsigned long long>(c.voxels), c.volume_um3, c.centroid_um.x, c.centroid_um.y,
                  c.centroid_um.z, c.bbox_min.x, c.bbox_min.y, c.bbox_min.z, c.bbox_max.x, c.bbox_max.y, c.bbox_max.z,
                  c.mean_intensity, c.min_intensity, c.max_intensity);
    out += line;
  }
  return out;
}

void remove_small_components(LabelVolume& labels, const ComponentTable& table, std::uint64_t min_voxels) {
  for (auto& id : labels.ids) {
    if (id == 0) continue;
    const ComponentStats* c = table.find(id);
    if (c == nullptr || c->voxels < min_voxels) id = 0;
  }
}

}  // namespace fluocast::label
