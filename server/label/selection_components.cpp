#include "label/selection_components.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <string>
#include <utility>
#include <vector>

#include <glm/common.hpp>

#include "core/value_range_grid.hpp"
#include "label/sparse_components.hpp"
#include "segment/mask_stats.hpp"
#include "segment/sparse_mask.hpp"

namespace fluocast::label {

namespace {

core::Error empty_selection() {
  return core::make_error(core::ErrorCode::kNotFound, "the channel has no selection (paint one first)");
}

// Components never share a voxel and (26-connected) never touch, so each keeps its own hashed
// palette colour: the same colour for an ID whichever form (dense or sparse) labelled it.
core::Status colour(SelectionComponents& out) {
  out.colors.entries.reserve(out.table.count());
  for (const ComponentStats& c : out.table.components) out.colors.entries.push_back({c.id, hashed_color(c.id)});
  auto lookup = dense_color_lookup(out.colors);
  if (!lookup) return lookup.error();
  out.lookup = std::move(*lookup);
  return {};
}

core::Result<SelectionComponents> dense_components(const core::Volume& mask, const core::Volume* intensity,
                                                   const SelectionComponentOptions& options) {
  if (intensity != nullptr && intensity->is_streamed()) {
    return core::make_error(core::ErrorCode::kUnsupported, "a selection held whole needs its channel in memory");
  }
  LabelVolume selected(mask.dims(), mask.spacing_um());
  const auto voxels = mask.as<const std::uint8_t>();
  if (voxels.size() != selected.ids.size()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the selection is not an 8-bit mask of its channel's size");
  }
  bool any = false;
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    selected.ids[i] = voxels[i] >= segment::kSelectedLevel ? 1u : 0u;
    any = any || selected.ids[i] != 0;
  }
  if (!any) return empty_selection();
  if (options.progress && !options.progress(0.1)) return core::make_error(core::ErrorCode::kCancelled, "cancelled");
  auto labels = connected_components(selected, options.connectivity);
  if (!labels) return labels.error();
  if (options.progress && !options.progress(0.6)) return core::make_error(core::ErrorCode::kCancelled, "cancelled");
  auto table = analyze_components(*labels, intensity);
  if (!table) return table.error();
  SelectionComponents out;
  out.table = std::move(*table);
  out.dense = std::make_shared<const LabelVolume>(std::move(*labels));
  if (auto s = colour(out); !s) return s.error();
  return out;
}

core::Result<SelectionComponents> sparse_components(const segment::SparseMask& mask, const core::Volume* intensity,
                                                    const SelectionComponentOptions& options) {
  if (mask.allocated_bricks() == 0) return empty_selection();
  SparseComponentOptions sparse;
  sparse.connectivity = options.connectivity;
  sparse.max_bytes = options.max_bookkeeping_bytes;
  if (options.progress) {
    sparse.progress = [&options](std::size_t done, std::size_t all) {
      return options.progress(all == 0 ? 0.0 : 0.9 * static_cast<double>(done) / static_cast<double>(all));
    };
  }
  render::SparseLabelIdsBuilder ids(mask.dims(), options.max_label_bytes);
  auto result = sparse_mask_components(mask, intensity, sparse, [&ids](glm::ivec3 origin, std::span<const std::uint32_t> brick) {
    ids.add_brick(origin, brick);
  });
  if (!result) return result.error();
  if (result->table.count() == 0) return empty_selection();
  auto built = ids.finish();
  if (!built) return built.error();
  SelectionComponents out;
  out.table = std::move(result->table);
  out.sparse = std::move(*built);
  out.bricks = result->bricks;
  if (auto s = colour(out); !s) return s.error();
  return out;
}

// Whether a voxel of storage value `v` is foreground (the same float comparison as Brainbow's).
template <typename T>
bool foreground(T v, double inv, float threshold) {
  if constexpr (std::is_same_v<T, float>) {
    if (!std::isfinite(v)) return 0.0f >= threshold;  // NaN/Inf normalize to 0
  }
  return static_cast<float>(static_cast<double>(v) * inv) >= threshold;
}

std::string mib(std::size_t bytes) { return std::to_string(std::max<std::size_t>(bytes >> 20, 1)) + " MiB"; }

}  // namespace

core::Result<SelectionComponents> threshold_components(const core::Volume& channel, float threshold,
                                                       const ThresholdComponentOptions& options) {
  if (!std::isfinite(threshold) || threshold < 0.0f || threshold > 1.0f) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the foreground threshold must lie in [0, 1]");
  }
  const glm::ivec3 dims = channel.dims();
  if (glm::any(glm::lessThanEqual(dims, glm::ivec3(0)))) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the channel holds no voxels");
  }
  constexpr int kEdge = segment::kSparseBrick;
  const glm::ivec3 grid = (dims + kEdge - 1) / kEdge;
  const std::size_t voxel_bytes = core::bytes_per_voxel(channel.type());
  const std::size_t plane_row_bytes = static_cast<std::size_t>(dims.x) * kEdge * voxel_bytes;  // one row of one brick layer
  // Rows per read: whole bricks, as many as the read bound allows (at least one brick row).
  const int rows = std::max(1, static_cast<int>(std::min<std::size_t>(options.max_read_bytes / std::max<std::size_t>(plane_row_bytes * kEdge, 1),
                                                                      static_cast<std::size_t>(grid.y)))) * kEdge;
  const double inv = intensity_inverse_scale(channel);
  const core::ValueRangeGrid* ranges = nullptr;
  if (const auto* surveyed = core::surveyed_source(channel); surveyed != nullptr) ranges = surveyed->ranges();
  // A brick may hold foreground unless the range grid shows its maximum below the threshold.
  const auto may_hold = [&](glm::ivec3 b) {
    if (ranges == nullptr) return true;
    const glm::ivec3 lo = b * kEdge;
    const auto span = ranges->range_over(lo, glm::min(lo + kEdge, dims));
    if (span.nan_or_negative_infinity || span.positive_infinity) return true;
    if (span.lo > span.hi) return 0.0f >= threshold;  // no finite voxel
    return static_cast<float>(static_cast<double>(span.hi) * inv) >= threshold;
  };

  SelectionComponents out;
  std::vector<std::pair<std::uint32_t, std::shared_ptr<const segment::SparseMask::Brick>>> bricks;
  std::size_t mask_bytes = 0;
  std::vector<std::byte> buffer;
  for (int bz = 0; bz < grid.z; ++bz) {
    if (options.progress && !options.progress(0.5 * bz / grid.z)) return core::make_error(core::ErrorCode::kCancelled, "cancelled");
    const int z0 = bz * kEdge;
    const int depth = std::min(kEdge, dims.z - z0);
    for (int y0 = 0; y0 < dims.y; y0 += rows) {
      const int height = std::min(rows, dims.y - y0);
      std::vector<glm::ivec3> wanted;
      for (int by = y0 / kEdge; by * kEdge < y0 + height; ++by)
        for (int bx = 0; bx < grid.x; ++bx) {
          if (may_hold({bx, by, bz})) wanted.push_back({bx, by, bz});
          else ++out.bricks_skipped;
        }
      if (wanted.empty()) continue;
      const glm::ivec3 origin(0, y0, z0), size(dims.x, height, depth);
      const std::size_t voxels = static_cast<std::size_t>(size.x) * size.y * size.z;
      buffer.resize(voxels * voxel_bytes);
      if (auto s = channel.read_box(origin, size, buffer); !s) return s.error();
      out.threshold_voxels_read += voxels;
      for (const glm::ivec3 b : wanted) {
        auto brick = std::make_shared<segment::SparseMask::Brick>();
        brick->voxels.assign(static_cast<std::size_t>(kEdge) * kEdge * kEdge, 0);
        segment::MaskSums& sums = brick->sums;
        const glm::ivec3 lo = b * kEdge;
        const glm::ivec3 hi = glm::min(lo + kEdge, dims);
        for (int z = lo.z; z < hi.z; ++z)
          for (int y = lo.y; y < hi.y; ++y) {
            const std::size_t row = (static_cast<std::size_t>(z - z0) * size.y + static_cast<std::size_t>(y - y0)) * size.x;
            for (int x = lo.x; x < hi.x; ++x) {
              const std::size_t i = row + static_cast<std::size_t>(x);
              bool selected = false;
              double normalized = 0.0;
              switch (channel.type()) {
                case core::DataType::kU8: {
                  const auto v = static_cast<std::uint8_t>(buffer[i]);
                  selected = foreground(v, inv, threshold);
                  normalized = v * inv;
                  break;
                }
                case core::DataType::kU16: {
                  std::uint16_t v;
                  std::memcpy(&v, buffer.data() + i * 2, 2);
                  selected = foreground(v, inv, threshold);
                  normalized = v * inv;
                  break;
                }
                case core::DataType::kF32: {
                  float v;
                  std::memcpy(&v, buffer.data() + i * 4, 4);
                  selected = foreground(v, inv, threshold);
                  normalized = std::isfinite(v) ? v * inv : 0.0;
                  break;
                }
              }
              if (!selected) continue;
              brick->voxels[(static_cast<std::size_t>(z - lo.z) * kEdge + static_cast<std::size_t>(y - lo.y)) * kEdge +
                            static_cast<std::size_t>(x - lo.x)] = 255;
              ++sums.selected;
              ++sums.nonzero;
              sums.value_sum += 255;
              sums.intensity_sum += normalized;
              sums.lo = glm::min(sums.lo, glm::ivec3(x, y, z));
              sums.hi = glm::max(sums.hi, glm::ivec3(x, y, z));
            }
          }
        if (sums.selected == 0) continue;
        mask_bytes += segment::SparseMask::brick_bytes();
        if (mask_bytes > options.max_mask_bytes) {
          return core::make_error(core::ErrorCode::kResourceExhausted,
                                  "the foreground of this channel at threshold " + std::to_string(threshold).substr(0, 4) +
                                      " fills more than " + mib(options.max_mask_bytes) +
                                      " of 32³ bricks; raise the threshold or raise --cache-mb to label it in memory");
        }
        const auto index = static_cast<std::uint32_t>((b.z * grid.y + b.y) * grid.x + b.x);
        bricks.emplace_back(index, std::move(brick));
      }
    }
  }
  if (bricks.empty()) {
    return core::make_error(core::ErrorCode::kNotFound, "no voxel of the channel reaches the foreground threshold");
  }
  std::sort(bricks.begin(), bricks.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  auto mask = segment::SparseMask::from_bricks(dims, channel.spacing_um(), std::move(bricks));
  if (!mask) return mask.error();
  SelectionComponentOptions analysis = options;
  if (options.progress) analysis.progress = [&options](double f) { return options.progress(0.5 + 0.5 * f); };
  auto components = sparse_components(**mask, &channel, analysis);
  if (!components) return components.error();
  components->threshold_voxels_read = out.threshold_voxels_read;
  components->bricks_skipped = out.bricks_skipped;
  return components;
}

core::Result<SelectionComponents> selection_components(const core::Volume& mask, const core::Volume* intensity,
                                                       const SelectionComponentOptions& options) {
  if (intensity != nullptr && intensity->dims() != mask.dims()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the selection and its channel differ in size");
  }
  if (const segment::SparseMask* sparse = segment::sparse_mask_of(mask); sparse != nullptr) {
    return sparse_components(*sparse, intensity, options);
  }
  if (mask.is_streamed() || mask.type() != core::DataType::kU8) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the selection is not an 8-bit mask");
  }
  return dense_components(mask, intensity, options);
}

}  // namespace fluocast::label
