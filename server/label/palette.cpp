#include "label/palette.hpp"

#include <algorithm>
#include <array>
#include <string>
#include <unordered_map>

#include "label/noise.hpp"

namespace fluocast::label {
namespace {

constexpr std::array<Rgb8, 16> kPalette = {{
    {40, 255, 60},    // GFP green
    {255, 40, 60},    // mCherry red
    {40, 220, 255},   // CFP cyan
    {255, 60, 230},   // magenta
    {255, 235, 40},   // YFP yellow
    {255, 140, 20},   // orange
    {90, 120, 255},   // BFP-like blue (kept bright)
    {170, 255, 40},   // lime
    {255, 120, 170},  // pink
    {40, 255, 190},   // teal
    {190, 80, 255},   // violet
    {255, 200, 120},  // apricot
    {120, 255, 120},  // mint
    {255, 90, 120},   // coral
    {120, 200, 255},  // sky
    {230, 255, 140},  // pale lime
}};

int distance2(Rgb8 a, Rgb8 b) {
  const int dr = int(a.r) - b.r, dg = int(a.g) - b.g, db = int(a.b) - b.b;
  return dr * dr + dg * dg + db * db;
}

std::size_t hashed_index(std::uint32_t id, std::uint32_t seed) { return hash32(id ^ hash32(seed + 0x9e3779b9u)) % kPalette.size(); }

}  // namespace

std::span<const Rgb8> fluorescent_palette() { return kPalette; }

Rgb8 hashed_color(std::uint32_t id, std::uint32_t seed) { return kPalette[hashed_index(id, seed)]; }

Rgb8 ColorTable::color_of(std::uint32_t id) const {
  auto it = std::lower_bound(entries.begin(), entries.end(), id, [](const ColorEntry& e, std::uint32_t v) { return e.id < v; });
  return it != entries.end() && it->id == id ? it->rgb : Rgb8{0};
}

core::Result<std::vector<Rgb8>> dense_color_lookup(const ColorTable& table, std::uint32_t max_entries) {
  const std::uint32_t largest = table.entries.empty() ? 0 : table.entries.back().id;
  if (largest >= max_entries) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "largest label ID " + std::to_string(largest) + " is too large for a dense colour lookup; "
                            "compact the IDs first");
  }
  std::vector<Rgb8> lookup(static_cast<std::size_t>(largest) + 1, Rgb8{0});
  for (const auto& e : table.entries) lookup[e.id] = e.rgb;
  return lookup;
}

std::vector<std::pair<std::uint32_t, std::uint32_t>> adjacent_ids(const LabelVolume& labels) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  const glm::ivec3 d = labels.dims;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x) {
        const std::uint32_t a = labels.at(x, y, z);
        if (a == 0) continue;
        // Forward half of the 26-neighbourhood: each touching pair of voxels seen once.
        for (int dz = 0; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              if (dz == 0 && (dy < 0 || (dy == 0 && dx <= 0))) continue;
              const int nx = x + dx, ny = y + dy, nz = z + dz;
              if (nx < 0 || ny < 0 || nx >= d.x || ny >= d.y || nz >= d.z) continue;
              const std::uint32_t b = labels.at(nx, ny, nz);
              if (b != 0 && b != a) pairs.emplace_back(std::min(a, b), std::max(a, b));
            }
      }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

core::Result<ColorTable> assign_colors(std::span<const LabelVolume* const> volumes, std::uint32_t seed) {
  std::vector<std::uint32_t> ids;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  for (const LabelVolume* v : volumes) {
    if (v == nullptr) return core::make_error(core::ErrorCode::kInvalidArgument, "null label volume");
    if (auto s = validate(*v); !s) return s.error();
    std::uint32_t last = 0;
    for (auto id : v->ids)
      if (id != 0 && id != last) ids.push_back(last = id);
    const auto adjacent = adjacent_ids(*v);
    pairs.insert(pairs.end(), adjacent.begin(), adjacent.end());
  }
  return assign_colors(ids, pairs, seed);
}

ColorTable assign_colors(std::span<const std::uint32_t> ids, std::span<const std::pair<std::uint32_t, std::uint32_t>> touching,
                         std::uint32_t seed) {
  std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> neighbours;
  for (auto id : ids)
    if (id != 0) neighbours.try_emplace(id);
  for (auto [a, b] : touching) {
    if (a == 0 || b == 0 || a == b) continue;
    neighbours[a].push_back(b);
    neighbours[b].push_back(a);
  }
  std::vector<std::uint32_t> order;
  order.reserve(neighbours.size());
  for (auto& [id, list] : neighbours) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    order.push_back(id);
  }
  // Welsh–Powell order: most constrained first; ties by id so the result is deterministic.
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    const auto na = neighbours[a].size(), nb = neighbours[b].size();
    return na != nb ? na > nb : a < b;
  });
  std::unordered_map<std::uint32_t, std::size_t> chosen;
  chosen.reserve(order.size());
  for (std::uint32_t id : order) {
    std::array<bool, kPalette.size()> used{};
    for (std::uint32_t n : neighbours[id])
      if (auto it = chosen.find(n); it != chosen.end()) used[it->second] = true;
    std::size_t pick = hashed_index(id, seed);
    if (used[pick]) {
      // Farthest (in RGB) from every neighbour colour; a used entry only when all 16 are taken.
      int best_score = -1;
      for (std::size_t k = 0; k < kPalette.size(); ++k) {
        int score = 1 << 20;
        for (std::uint32_t n : neighbours[id])
          if (auto it = chosen.find(n); it != chosen.end()) score = std::min(score, distance2(kPalette[k], kPalette[it->second]));
        if (!used[k]) score += 1 << 21;
        if (score > best_score) {
          best_score = score;
          pick = k;
        }
      }
    }
    chosen[id] = pick;
  }
  ColorTable table;
  table.entries.reserve(chosen.size());
  for (auto [id, k] : chosen) table.entries.push_back({id, kPalette[k]});
  std::sort(table.entries.begin(), table.entries.end(), [](const ColorEntry& a, const ColorEntry& b) { return a.id < b.id; });
  return table;
}

core::Result<ColorTable> assign_colors(const LabelVolume& labels, std::uint32_t seed) {
  const LabelVolume* one[] = {&labels};
  return assign_colors(std::span<const LabelVolume* const>(one), seed);
}

core::Result<std::vector<std::uint8_t>> colorize(const LabelVolume& labels, const ColorTable& table,
                                                 const core::Volume* intensity) {
  if (auto s = validate(labels); !s) return s.error();
  std::vector<float> value;
  if (intensity != nullptr) {
    if (intensity->dims() != labels.dims) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "intensity volume and labels differ in size");
    }
    auto v = normalized_intensity(*intensity);
    if (!v) return v.error();
    value = std::move(*v);
  }
  std::vector<std::uint8_t> rgb(labels.voxel_count() * 3, 0);
  std::uint32_t last_id = 0;
  Rgb8 last_rgb{0};
  for (std::size_t i = 0; i < labels.ids.size(); ++i) {
    const std::uint32_t id = labels.ids[i];
    if (id == 0) continue;
    if (id != last_id) {  // runs of one ID are common: skip the lookup
      last_id = id;
      last_rgb = table.color_of(id);
    }
    const float k = value.empty() ? 1.0f : value[i];
    rgb[3 * i + 0] = static_cast<std::uint8_t>(last_rgb.r * k + 0.5f);
    rgb[3 * i + 1] = static_cast<std::uint8_t>(last_rgb.g * k + 0.5f);
    rgb[3 * i + 2] = static_cast<std::uint8_t>(last_rgb.b * k + 0.5f);
  }
  return rgb;
}

}  // namespace fluocast::label
