#pragma once
// Component analysis (SPEC §7 "the result is also a labeling", issue #8 item 3): connected-component
// labeling by union-find, and per-ID statistics of any label volume (Brainbow output, CCL output,
// tracked labels) with CSV export.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <glm/common.hpp>
#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "label/label_volume.hpp"

namespace fluocast::label {

enum class Connectivity : std::uint8_t { k6 = 6, k26 = 26 };

// 1 where the normalized intensity is ≥ threshold, else 0 (threshold in [0, 1]).
core::Result<LabelVolume> threshold_mask(const core::Volume& volume, float threshold);

// Connected components of the nonzero voxels. With split_by_id, only neighbours carrying the same
// ID connect (so a disconnected Brainbow ID becomes several components); without, any nonzero
// neighbours connect. Output IDs are 1..K in raster order of each component's first voxel.
core::Result<LabelVolume> connected_components(const LabelVolume& input, Connectivity connectivity,
                                               bool split_by_id = false);

// Renumbers the nonzero IDs to 1..K in raster order of first appearance (K = distinct IDs).
LabelVolume compact_ids(const LabelVolume& labels);

struct ComponentStats {
  std::uint32_t id = 0;
  std::uint64_t voxels = 0;
  double volume_um3 = 0.0;
  glm::dvec3 centroid_um{0.0};  // mean of voxel centres, voxel (x,y,z) centred at (x+½, y+½, z+½)·spacing
  glm::ivec3 bbox_min{0};       // voxel indices, inclusive
  glm::ivec3 bbox_max{0};
  // Intensity in storage units of the analyzed volume (0 when no intensity volume was given).
  double mean_intensity = 0.0;
  double min_intensity = 0.0;
  double max_intensity = 0.0;
};

struct ComponentTable {
  std::vector<ComponentStats> components;  // sorted by id
  std::uint64_t foreground_voxels = 0;
  std::size_t count() const { return components.size(); }
  const ComponentStats* find(std::uint32_t id) const;
};

// One component's sums as analyze_components gathers them (voxel indices; intensity in storage
// units, non-finite values as 0), mergeable (components gathered in pieces, e.g. tiles).
struct ComponentSums {
  std::uint64_t voxels = 0;
  glm::dvec3 sum{0.0};
  glm::ivec3 lo{std::numeric_limits<int>::max()};
  glm::ivec3 hi{std::numeric_limits<int>::min()};
  double sum_i = 0.0;
  double min_i = std::numeric_limits<double>::infinity();
  double max_i = -std::numeric_limits<double>::infinity();

  void add(glm::ivec3 voxel) {
    ++voxels;
    sum += glm::dvec3(voxel);
    lo = glm::min(lo, voxel);
    hi = glm::max(hi, voxel);
  }
  void add(glm::ivec3 voxel, double intensity);
  void merge(const ComponentSums& other);
  // The statistics row (intensity fields only `with_intensity`).
  ComponentStats stats(std::uint32_t id, glm::dvec3 spacing_um, bool with_intensity) const;
};

// Statistics per nonzero ID. intensity may be null; when given its dims must match.
core::Result<ComponentTable> analyze_components(const LabelVolume& labels, const core::Volume* intensity = nullptr);

// Header: id,voxels,volume_um3,centroid_x_um,centroid_y_um,centroid_z_um,bbox_min_x,bbox_min_y,
// bbox_min_z,bbox_max_x,bbox_max_y,bbox_max_z,mean_intensity,min_intensity,max_intensity
std::string components_csv(const ComponentTable& table);

// Removes components with fewer than min_voxels voxels (sets them to 0).
void remove_small_components(LabelVolume& labels, const ComponentTable& table, std::uint64_t min_voxels);

}  // namespace fluocast::label
