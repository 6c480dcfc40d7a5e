#include "synthetic_cells.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

namespace fluocast::label::reference {

CellScene make_touching_cells(glm::ivec3 dims, int nx, int ny, int nz, std::uint32_t seed) {
  CellScene scene;
  scene.dims = dims;
  scene.seed = seed;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.08, 0.08);
  const glm::dvec3 cell{double(dims.x) / nx, double(dims.y) / ny, double(dims.z) / nz};
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        Cell c;
        c.centre = glm::dvec3((i + 0.5 + jitter(rng)) * cell.x, (j + 0.5 + jitter(rng)) * cell.y, (k + 0.5) * cell.z);
        // Slightly larger than half the spacing so neighbours overlap (touch).
        c.radius = 0.55 * std::min(cell.x, cell.y);
        scene.cells.push_back(c);
      }
  scene.z_squash = std::min(1.0, 0.55 * cell.z / (0.55 * std::min(cell.x, cell.y)));
  return scene;
}

Rendered render_cells(const CellScene& scene) {
  const glm::ivec3 d = scene.dims;
  Rendered out{core::Volume(d, core::DataType::kU8, scene.spacing_um), LabelVolume(d, scene.spacing_um)};
  std::mt19937 rng(scene.seed * 7919u + 1u);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  auto voxels = out.volume.as<std::uint8_t>();
  std::size_t i = 0;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x, ++i) {
        double best = 0.0;
        int best_cell = -1;
        for (std::size_t c = 0; c < scene.cells.size(); ++c) {
          const Cell& cell = scene.cells[c];
          const glm::dvec3 p = glm::dvec3(x, y, z) - cell.centre;
          const double r = std::sqrt(p.x * p.x + p.y * p.y + (p.z / scene.z_squash) * (p.z / scene.z_squash)) / cell.radius;
          if (r >= 1.0) continue;
          const double profile = std::cos(r * 1.5707963267948966);  // 1 at the centre, 0 at the rim
          if (profile > best) {
            best = profile;
            best_cell = static_cast<int>(c);
          }
        }
        double value = best > 0.0 ? 0.15 + 0.8 * best : 0.0;
        if (scene.noise_amplitude > 0.0) value += scene.noise_amplitude * noise(rng);
        voxels[i] = static_cast<std::uint8_t>(std::clamp(value, 0.0, 1.0) * 255.0 + 0.5);
        if (best_cell >= 0) out.truth.ids[i] = static_cast<std::uint32_t>(best_cell + 1);
      }
  out.volume.compute_range();
  return out;
}

CellScene moved(const CellScene& scene, double max_step, std::uint32_t seed) {
  // Tissue-like motion: a common drift plus a small jitter per cell, so neighbours keep roughly
  // their distance (cells do not interpenetrate) while every cell moves.
  CellScene next = scene;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> step(-max_step, max_step);
  std::uniform_real_distribution<double> jitter(-0.25 * max_step, 0.25 * max_step);
  const glm::dvec3 drift(step(rng), step(rng), 0.0);
  for (Cell& c : next.cells) {
    c.centre.x = std::clamp(c.centre.x + drift.x + jitter(rng), 0.0, double(scene.dims.x - 1));
    c.centre.y = std::clamp(c.centre.y + drift.y + jitter(rng), 0.0, double(scene.dims.y - 1));
  }
  return next;
}

namespace {

// Voxels per reference ID, per label, and per (reference, label) pair.
struct Overlaps {
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint64_t> shared;
  std::map<std::uint32_t, std::uint64_t> n_reference, n_label;
};

Overlaps overlaps_of(const LabelVolume& labels, const LabelVolume& reference) {
  Overlaps o;
  for (std::size_t i = 0; i < labels.ids.size(); ++i) {
    const std::uint32_t r = reference.ids[i], l = labels.ids[i];
    if (r) ++o.n_reference[r];
    if (l) ++o.n_label[l];
    if (r && l) ++o.shared[{r, l}];
  }
  return o;
}

// Each reference ID's best IoU with any label (0 when it meets none).
std::map<std::uint32_t, double> best_iou(Overlaps& o) {
  std::map<std::uint32_t, double> best;
  for (auto [r, n] : o.n_reference) best[r] = 0.0;
  for (const auto& [pair, n] : o.shared) {
    const double v = double(n);
    best[pair.first] = std::max(best[pair.first], v / (double(o.n_reference[pair.first]) + double(o.n_label[pair.second]) - v));
  }
  return best;
}

}  // namespace

TruthMatch match_to_truth(const LabelVolume& labels, const LabelVolume& truth) {
  Overlaps o = overlaps_of(labels, truth);
  TruthMatch m;
  m.label_count = o.n_label.size();
  m.truth_count = o.n_reference.size();
  m.min_iou = o.n_reference.empty() ? 0.0 : 1.0;
  for (auto [t, best] : best_iou(o)) {
    m.mean_iou += best;
    m.min_iou = std::min(m.min_iou, best);
    if (best >= 0.8) ++m.cells_above_08;
  }
  if (!o.n_reference.empty()) m.mean_iou /= double(o.n_reference.size());
  return m;
}

double weighted_matched_iou(const LabelVolume& labels, const LabelVolume& reference) {
  Overlaps o = overlaps_of(labels, reference);
  double sum = 0.0, voxels = 0.0;
  for (auto [r, best] : best_iou(o)) {
    sum += best * double(o.n_reference[r]);
    voxels += double(o.n_reference[r]);
  }
  return voxels > 0.0 ? sum / voxels : 0.0;
}

std::vector<MergePass> cell_scene_passes() {
  MergePass strict;
  strict.measure.kind = MeasureKind::kCell;
  strict.measure.cell = {1.0f, 0.2f, 0.7f, 0.0f, 0.4f, 0.7f};
  strict.iterations = 60;
  MergePass fill = strict;
  fill.measure.cell.k1 = 1.0f;
  fill.iterations = 100;
  fill.size_limit = 60;
  return {strict, fill};
}

LinkRecovery link_recovery(const std::vector<Rendered>& frames, const std::vector<LabelVolume>& tracked,
                           std::uint32_t cell_count) {
  auto track_of = [&](std::size_t t, std::uint32_t cell) {
    std::map<std::uint32_t, int> votes;
    const auto& truth = frames[t].truth.ids;
    for (std::size_t i = 0; i < truth.size(); ++i)
      if (truth[i] == cell && tracked[t].ids[i] != 0) ++votes[tracked[t].ids[i]];
    std::uint32_t best = 0;
    int most = 0;
    for (auto [id, v] : votes)
      if (v > most) {
        best = id;
        most = v;
      }
    return best;
  };
  LinkRecovery r;
  for (std::size_t t = 0; t + 1 < std::min(frames.size(), tracked.size()); ++t)
    for (std::uint32_t c = 1; c <= cell_count; ++c) {
      ++r.links;
      const std::uint32_t id = track_of(t, c);
      r.recovered += id != 0 && id == track_of(t + 1, c);
    }
  return r;
}

}  // namespace fluocast::label::reference
