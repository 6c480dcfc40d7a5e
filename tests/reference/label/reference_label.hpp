#pragma once
// CPU twins for the label module, written for clarity over speed (small volumes only):
// measures in double precision, Alg. 5.4 as a literal per-voxel loop, connected components by
// breadth-first flood fill, a plain union-find (the CCL benchmark baseline) and brute-force
// bipartite matching.
#include <cstdint>
#include <map>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "label/feature_measure.hpp"
#include "label/label_volume.hpp"
#include "label/tracking.hpp"

namespace fluocast::label::reference {

// The feature measure in double precision, neighbours clamped at borders (same definition).
std::vector<double> measure(std::span<const float> intensity, glm::ivec3 dims, const MeasureParams& params);

// One synchronous iteration of Alg. 5.4/5.5, written voxel by voxel. `sizes` maps an ID to its
// voxel count at the last recount (empty: no size constraint); IDs with more than size_limit
// voxels are fixed and outrank all other IDs in the neighbourhood maximum.
LabelVolume merge_iteration(const LabelVolume& ids, std::span<const float> measure,
                            const std::map<std::uint32_t, std::uint64_t>& sizes, std::uint64_t size_limit,
                            std::uint32_t seed, std::uint32_t iteration);
// Voxels per ID.
std::map<std::uint32_t, std::uint64_t> id_sizes(const LabelVolume& ids);

// Flood fill of nonzero voxels (6 or 26 neighbours); IDs 1..K in raster order of first voxel.
LabelVolume flood_fill_components(const LabelVolume& input, int connectivity);

// The textbook two-pass union-find CCL (26-connectivity), the baseline of the CCL benchmark.
LabelVolume union_find_components(const LabelVolume& input);

// Maximum total weight over all matchings, by exhaustive search (≤ ~8 nodes per side).
std::uint64_t brute_force_matching_weight(std::span<const OverlapEdge> edges);

}  // namespace fluocast::label::reference
