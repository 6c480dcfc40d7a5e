#pragma once
// Colours for labels (SPEC §7): bright fluorescent-like colours, modulated by the original
// intensity. A colour table assigns each ID a palette entry so that components that touch get
// different colours where the palette allows (greedy graph colouring of the adjacency graph); the
// choice is seeded and stable, and a tracked cell keeps its colour because it keeps its ID.
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"
#include "label/label_volume.hpp"

namespace fluocast::label {

using Rgb8 = glm::u8vec3;

// 16 saturated colours resembling common fluorophores (GFP green, mCherry red, CFP cyan, ...).
std::span<const Rgb8> fluorescent_palette();
// Stateless fallback: palette entry chosen by a hash of (id, seed); what a shader can do per voxel.
Rgb8 hashed_color(std::uint32_t id, std::uint32_t seed = 0);

struct ColorEntry {
  std::uint32_t id = 0;
  Rgb8 rgb{0};
};

struct ColorTable {
  std::vector<ColorEntry> entries;  // sorted by id; id 0 (background) is never present
  Rgb8 color_of(std::uint32_t id) const;  // black for unknown IDs and 0
};

// A lookup indexed by ID (entry 0 black) for the renderer's colour buffer: use it on compact IDs
// (compact_ids(), track IDs). Errors when the largest ID exceeds max_entries.
core::Result<std::vector<Rgb8>> dense_color_lookup(const ColorTable& table, std::uint32_t max_entries = 1u << 24);

// Pairs of IDs that touch (26-neighbourhood), each pair once with a < b, sorted.
std::vector<std::pair<std::uint32_t, std::uint32_t>> adjacent_ids(const LabelVolume& labels);

// Greedy colouring over the union of the volumes' adjacency (pass every timepoint of a tracked
// series so a cell's colour stays distinct from its neighbours at all times). Each ID prefers its
// hashed colour, else the free palette entry farthest in RGB from its neighbours' colours.
core::Result<ColorTable> assign_colors(std::span<const LabelVolume* const> volumes, std::uint32_t seed = 0);
core::Result<ColorTable> assign_colors(const LabelVolume& labels, std::uint32_t seed = 0);
// The same colouring from the IDs and the pairs that touch (labels kept in pieces, e.g. tiles).
ColorTable assign_colors(std::span<const std::uint32_t> ids, std::span<const std::pair<std::uint32_t, std::uint32_t>> touching,
                         std::uint32_t seed = 0);

// RGB8 volume (3 bytes per voxel, x-fastest): the ID's colour times the normalized intensity
// (intensity ignored when null: flat colours). Dims must match.
core::Result<std::vector<std::uint8_t>> colorize(const LabelVolume& labels, const ColorTable& table,
                                                 const core::Volume* intensity);

}  // namespace fluocast::label
