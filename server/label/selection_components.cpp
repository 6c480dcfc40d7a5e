#include "label/selection_components.hpp"

#include <string>
#include <utility>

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

}  // namespace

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
