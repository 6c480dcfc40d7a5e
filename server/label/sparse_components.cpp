#include "label/sparse_components.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <string>
#include <vector>

#include <glm/common.hpp>

#include "segment/mask_stats.hpp"

namespace fluocast::label {

namespace {

constexpr int kEdge = segment::kSparseBrick;
constexpr std::size_t kBrickVoxels = static_cast<std::size_t>(kEdge) * kEdge * kEdge;
constexpr std::size_t kFace = static_cast<std::size_t>(kEdge) * kEdge;
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

std::size_t local_index(int x, int y, int z) {
  return (static_cast<std::size_t>(z) * kEdge + static_cast<std::size_t>(y)) * kEdge + static_cast<std::size_t>(x);
}

// The sums of one provisional component (merged into its root at the end).
struct Sums {
  ComponentSums sums;
  std::uint64_t first = std::numeric_limits<std::uint64_t>::max();  // raster index of its first voxel

  void merge(const Sums& o) {
    sums.merge(o.sums);
    first = std::min(first, o.first);
  }
};

// Union-find over provisional IDs; the root is the smallest ID of its set.
class Forest {
 public:
  std::uint32_t add() {
    parent_.push_back(static_cast<std::uint32_t>(parent_.size()));
    return parent_.back();
  }
  std::uint32_t find(std::uint32_t i) {
    while (parent_[i] != i) {
      parent_[i] = parent_[parent_[i]];
      i = parent_[i];
    }
    return i;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) parent_[b] = a; else parent_[a] = b;
  }
  std::size_t size() const { return parent_.size(); }

 private:
  std::vector<std::uint32_t> parent_;
};

// Neighbour offsets: all of them (cross-brick pairs are taken by the later brick) and the
// backward half (each pair inside a brick once).
std::vector<glm::ivec3> offsets(Connectivity connectivity, bool backward_only) {
  std::vector<glm::ivec3> out;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        if (connectivity == Connectivity::k6 && std::abs(dx) + std::abs(dy) + std::abs(dz) != 1) continue;
        const bool backward = dz < 0 || (dz == 0 && (dy < 0 || (dy == 0 && dx < 0)));
        if (backward_only && !backward) continue;
        out.push_back({dx, dy, dz});
      }
  return out;
}

// Labels one brick's selected voxels 1..n in raster order of each component's first voxel
// (`labels`, kBrickVoxels); `scratch` is the per-voxel union-find. Returns n.
std::uint32_t label_brick(const std::vector<std::uint8_t>& voxels, const std::vector<glm::ivec3>& backward,
                          std::vector<std::uint32_t>& labels, std::vector<std::uint32_t>& scratch) {
  const auto find = [&](std::uint32_t i) {
    while (scratch[i] != i) {
      scratch[i] = scratch[scratch[i]];
      i = scratch[i];
    }
    return i;
  };
  for (int z = 0; z < kEdge; ++z)
    for (int y = 0; y < kEdge; ++y)
      for (int x = 0; x < kEdge; ++x) {
        const auto i = static_cast<std::uint32_t>(local_index(x, y, z));
        scratch[i] = i;
        if (voxels[i] < segment::kSelectedLevel) continue;
        for (const glm::ivec3 o : backward) {
          const int nx = x + o.x, ny = y + o.y, nz = z + o.z;
          if (nx < 0 || ny < 0 || nz < 0 || nx >= kEdge || ny >= kEdge) continue;
          const auto j = static_cast<std::uint32_t>(local_index(nx, ny, nz));
          if (voxels[j] < segment::kSelectedLevel) continue;
          const std::uint32_t a = find(i), b = find(j);
          if (a != b) scratch[std::max(a, b)] = std::min(a, b);
        }
      }
  // The root of each set is its smallest (first) voxel: numbering roots in raster order numbers
  // components by their first voxel.
  std::uint32_t next = 0;
  for (std::uint32_t i = 0; i < kBrickVoxels; ++i) {
    if (voxels[i] < segment::kSelectedLevel) {
      labels[i] = 0;
      continue;
    }
    const std::uint32_t root = find(i);
    labels[i] = root == i ? ++next : labels[root];
  }
  return next;
}

// The three far faces (x, y, z = kEdge - 1) of a brick as provisional IDs + 1 (0 = none): all a
// later brick can touch.
struct Faces {
  std::array<std::vector<std::uint32_t>, 3> face;  // x: [z][y], y: [z][x], z: [y][x]
};

std::string mib(std::size_t bytes) {
  return std::to_string((bytes + (std::size_t{1} << 20) - 1) >> 20) + " MiB";
}

}  // namespace

core::Result<SparseComponentResult> sparse_mask_components(const segment::SparseMask& mask,
                                                           const core::Volume* intensity,
                                                           const SparseComponentOptions& options,
                                                           const SparseLabelVisitor& visit) {
  const glm::ivec3 dims = mask.dims();
  if (intensity != nullptr && intensity->dims() != dims) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "intensity volume and selection differ in size");
  }
  const glm::dvec3 spacing = mask.spacing_um();
  const glm::ivec3 grid = mask.grid();
  const std::vector<glm::ivec3> backward = offsets(options.connectivity, true);
  const std::vector<glm::ivec3> all = offsets(options.connectivity, false);
  const std::size_t total = mask.allocated_bricks();

  SparseComponentResult result;
  Forest forest;
  std::vector<Sums> sums;
  std::map<std::uint32_t, Faces> faces;  // bricks a later brick may still touch
  std::vector<std::uint32_t> base;       // per allocated brick (index order): its first provisional ID
  base.reserve(total);
  std::vector<std::uint32_t> labels(kBrickVoxels), scratch(kBrickVoxels);
  const std::size_t fixed_bytes = 2 * kBrickVoxels * sizeof(std::uint32_t) + total * sizeof(std::uint32_t);
  const auto bytes_now = [&] {
    return fixed_bytes + sums.capacity() * sizeof(Sums) + forest.size() * sizeof(std::uint32_t) +
           faces.size() * (3 * kFace * sizeof(std::uint32_t) + 64);
  };
  const auto brick_index = [&](glm::ivec3 b) {
    return static_cast<std::uint32_t>((b.z * grid.y + b.y) * grid.x + b.x);
  };

  core::Status status;
  std::size_t done = 0;
  mask.for_each_brick([&](std::uint32_t index, const segment::SparseMask::Brick& brick) {
    if (!status) return;
    if (options.progress && !options.progress(done, total)) {
      status = core::make_error(core::ErrorCode::kCancelled, "the component analysis was cancelled");
      return;
    }
    const glm::ivec3 origin = mask.brick_origin(index);
    const glm::ivec3 cell = origin / kEdge;
    const glm::ivec3 extent = glm::min(origin + kEdge, dims) - origin;
    // Faces two brick layers behind can touch no brick from here on.
    if (cell.z >= 2) faces.erase(faces.begin(), faces.lower_bound(brick_index({0, 0, cell.z - 1})));

    const std::uint32_t count = label_brick(brick.voxels, backward, labels, scratch);
    const auto first_id = static_cast<std::uint32_t>(forest.size());
    base.push_back(first_id);
    for (std::uint32_t k = 0; k < count; ++k) forest.add();
    sums.resize(forest.size());

    core::Volume channel_box;
    if (intensity != nullptr && count > 0) {
      channel_box = core::Volume(extent, intensity->type(), intensity->spacing_um());
      if (auto s = intensity->read_box(origin, extent, channel_box.bytes()); !s) {
        status = s;
        return;
      }
      result.channel_voxels_read += channel_box.voxel_count();
    }
    for (int z = 0; z < extent.z; ++z)
      for (int y = 0; y < extent.y; ++y)
        for (int x = 0; x < extent.x; ++x) {
          const std::uint32_t local = labels[local_index(x, y, z)];
          if (local == 0) continue;
          const std::uint32_t id = first_id + local - 1;
          const glm::ivec3 p = origin + glm::ivec3(x, y, z);
          Sums& s = sums[id];
          s.first = std::min<std::uint64_t>(
              s.first, (static_cast<std::uint64_t>(p.z) * dims.y + static_cast<std::uint64_t>(p.y)) * dims.x + p.x);
          if (intensity != nullptr) {
            s.sums.add(p, channel_box.raw(x, y, z));
          } else {
            s.sums.add(p);
          }
          // Across the brick's near faces: neighbours in earlier bricks (their far faces).
          if (x != 0 && y != 0 && z != 0) continue;
          for (const glm::ivec3 o : all) {
            const glm::ivec3 q = p + o;
            if (glm::any(glm::lessThan(q, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(q, dims))) continue;
            const glm::ivec3 qb = q / kEdge;
            const std::uint32_t qi = brick_index(qb);
            if (qi >= index) continue;  // this brick, or a later one (which takes the pair)
            auto it = faces.find(qi);
            if (it == faces.end()) continue;  // no selection there
            const glm::ivec3 l = q - qb * kEdge;
            std::uint32_t other = 0;
            if (l.z == kEdge - 1) other = it->second.face[2][static_cast<std::size_t>(l.y) * kEdge + l.x];
            else if (l.y == kEdge - 1) other = it->second.face[1][static_cast<std::size_t>(l.z) * kEdge + l.x];
            else if (l.x == kEdge - 1) other = it->second.face[0][static_cast<std::size_t>(l.z) * kEdge + l.y];
            if (other != 0) forest.unite(id, other - 1);
          }
        }
    if (count > 0) {
      Faces f;
      for (auto& face : f.face) face.assign(kFace, 0);
      const auto provisional = [&](int x, int y, int z) {
        const std::uint32_t local = labels[local_index(x, y, z)];
        return local == 0 ? 0u : first_id + local;
      };
      for (int a = 0; a < kEdge; ++a)
        for (int b = 0; b < kEdge; ++b) {
          f.face[0][static_cast<std::size_t>(a) * kEdge + b] = provisional(kEdge - 1, b, a);
          f.face[1][static_cast<std::size_t>(a) * kEdge + b] = provisional(b, kEdge - 1, a);
          f.face[2][static_cast<std::size_t>(a) * kEdge + b] = provisional(b, a, kEdge - 1);
        }
      faces.emplace(index, std::move(f));
    }
    ++done;
    result.peak_bytes = std::max(result.peak_bytes, bytes_now());
    if (result.peak_bytes > options.max_bytes) {
      status = core::make_error(core::ErrorCode::kResourceExhausted,
                                "the components of this selection need more than " + mib(options.max_bytes) +
                                    " of bookkeeping (" + std::to_string(forest.size()) +
                                    " pieces so far); select fewer or larger structures");
    }
  });
  if (!status) return status.error();
  faces.clear();

  // Merge each provisional component into its root; number roots by their first voxel.
  std::vector<std::uint32_t> roots;
  for (std::uint32_t id = 0; id < forest.size(); ++id) {
    const std::uint32_t root = forest.find(id);
    if (root == id) {
      roots.push_back(id);
    } else {
      sums[root].merge(sums[id]);
    }
  }
  std::sort(roots.begin(), roots.end(), [&](std::uint32_t a, std::uint32_t b) { return sums[a].first < sums[b].first; });
  std::vector<std::uint32_t> final_id(forest.size(), 0);
  result.table.components.reserve(roots.size());
  for (std::size_t k = 0; k < roots.size(); ++k) {
    const ComponentSums& s = sums[roots[k]].sums;
    final_id[roots[k]] = static_cast<std::uint32_t>(k + 1);
    result.table.foreground_voxels += s.voxels;
    result.table.components.push_back(s.stats(static_cast<std::uint32_t>(k + 1), spacing, intensity != nullptr));
  }
  result.bricks = total;
  result.provisional = forest.size();

  if (visit) {
    // Second pass: the same local labelling (deterministic), mapped to the final IDs.
    std::size_t b = 0;
    mask.for_each_brick([&](std::uint32_t index, const segment::SparseMask::Brick& brick) {
      const std::uint32_t count = label_brick(brick.voxels, backward, labels, scratch);
      const std::uint32_t first_id = base[b++];
      for (std::size_t i = 0; i < kBrickVoxels; ++i) {
        if (labels[i] != 0) labels[i] = final_id[forest.find(first_id + labels[i] - 1)];
      }
      (void)count;
      visit(mask.brick_origin(index), labels);
    });
  }
  return result;
}

}  // namespace fluocast::label
