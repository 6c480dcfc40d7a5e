#include "session/label_codec.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace fluocast::session {

namespace v1 = fluocast::v1;

namespace {

core::Error invalid(std::string message) {
  return core::make_error(core::ErrorCode::kInvalidArgument, std::move(message));
}

core::Result<label::MergePass> pass_from_proto(const v1::MergePass& m, std::size_t index) {
  const std::string where = "pass " + std::to_string(index + 1) + ": ";
  label::MergePass pass;
  switch (m.measure()) {
    case v1::LABEL_MEASURE_GRADIENT:
      pass.measure.kind = label::MeasureKind::kGradient;
      pass.measure.sigma = m.sigma();
      break;
    case v1::LABEL_MEASURE_CELL: {
      pass.measure.kind = label::MeasureKind::kCell;
      const auto& c = m.cell();
      pass.measure.cell = {c.t1(), c.k1(), c.k2(), c.t3(), c.k3(), c.k4()};
      break;
    }
    case v1::LABEL_MEASURE_CONSTANT: pass.measure.kind = label::MeasureKind::kConstant; break;
    default: return invalid(where + "measure must be gradient, cell or constant");
  }
  if (m.iterations() == 0 || m.iterations() > static_cast<std::uint32_t>(kMaxLiveIterations)) {
    return invalid(where + "iterations must be in 1.." + std::to_string(kMaxLiveIterations));
  }
  pass.iterations = static_cast<int>(m.iterations());
  pass.size_limit = m.size_limit();
  if (auto s = label::validate(pass.measure); !s) return invalid(where + s.error().message);
  return pass;
}

v1::Color color_to_proto(label::Rgb8 rgb) {
  v1::Color c;
  c.set_r(static_cast<float>(rgb.r) / 255.0f);
  c.set_g(static_cast<float>(rgb.g) / 255.0f);
  c.set_b(static_cast<float>(rgb.b) / 255.0f);
  return c;
}

void vec3_to_proto(double x, double y, double z, v1::Vec3* out) {
  out->set_x(x);
  out->set_y(y);
  out->set_z(z);
}

}  // namespace

core::Result<label::BrainbowParams> brainbow_params_from_proto(const v1::BrainbowParams& m, LabelPresetUse use) {
  label::BrainbowParams params;
  params.seed = m.seed() == 0 ? 1u : m.seed();
  if (m.has_foreground_threshold()) params.foreground_threshold = m.foreground_threshold();
  v1::LabelPreset preset = m.preset();
  if (preset == v1::LABEL_PRESET_UNSPECIFIED) {
    preset = use == LabelPresetUse::kTracking ? v1::LABEL_PRESET_TRACKING : v1::LABEL_PRESET_THESIS;
  }
  switch (preset) {
    case v1::LABEL_PRESET_THESIS: params.passes = label::thesis_brainbow_passes(); break;
    case v1::LABEL_PRESET_CELLS: params.passes = label::thesis_cell_passes(); break;
    case v1::LABEL_PRESET_TRACKING: params.passes = label::tracking_passes(); break;
    default: return invalid("unknown label preset");
  }
  if (m.passes_size() > 0) {
    if (static_cast<std::size_t>(m.passes_size()) > label::kMaxPasses) {
      return invalid("at most " + std::to_string(label::kMaxPasses) + " passes");
    }
    params.passes.clear();
    for (int i = 0; i < m.passes_size(); ++i) {
      auto pass = pass_from_proto(m.passes(i), static_cast<std::size_t>(i));
      if (!pass) return pass.error();
      params.passes.push_back(*pass);
    }
  }
  int total = 0;
  for (const auto& p : params.passes) total += p.iterations;
  if (total > kMaxLiveIterations) {
    return invalid("at most " + std::to_string(kMaxLiveIterations) + " iterations in all passes together");
  }
  if (auto s = label::validate(params); !s) return s.error();
  return params;
}

void component_page_to_proto(const label::ComponentTable& table, const label::ColorTable& colors,
                             v1::ComponentSort sort, std::uint32_t offset, std::uint32_t limit,
                             v1::ComponentList* out) {
  if (sort == v1::COMPONENT_SORT_UNSPECIFIED) sort = v1::COMPONENT_SORT_VOXELS;
  if (limit == 0 || limit > kMaxComponentPage) limit = kMaxComponentPage;
  const auto& all = table.components;
  out->set_foreground_voxels(table.foreground_voxels);
  out->set_total_components(static_cast<std::uint32_t>(all.size()));
  out->set_offset(offset);
  out->set_sort(sort);
  if (offset >= all.size()) return;
  std::vector<std::uint32_t> order(all.size());
  std::iota(order.begin(), order.end(), 0u);
  if (sort == v1::COMPONENT_SORT_VOXELS) {
    // Largest first; equal sizes by id so pages never overlap or skip.
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
      return all[a].voxels > all[b].voxels;
    });
  }
  const std::size_t end = std::min<std::size_t>(all.size(), static_cast<std::size_t>(offset) + limit);
  for (std::size_t i = offset; i < end; ++i) {
    const label::ComponentStats& c = all[order[i]];
    v1::ComponentStats* s = out->add_components();
    s->set_id(c.id);
    s->set_voxels(c.voxels);
    s->set_volume_um3(c.volume_um3);
    vec3_to_proto(c.centroid_um.x, c.centroid_um.y, c.centroid_um.z, s->mutable_centroid_um());
    vec3_to_proto(c.bbox_min.x, c.bbox_min.y, c.bbox_min.z, s->mutable_bbox_min());
    vec3_to_proto(c.bbox_max.x, c.bbox_max.y, c.bbox_max.z, s->mutable_bbox_max());
    s->set_mean_intensity(c.mean_intensity);
    s->set_min_intensity(c.min_intensity);
    s->set_max_intensity(c.max_intensity);
    *s->mutable_color() = color_to_proto(colors.color_of(c.id));
  }
}

void tracks_to_proto(std::span<const label::Track> tracks, std::span<const label::TrackPoint> points,
                     std::span<const label::TrackEvent> events, bool optimal, v1::Tracks* out) {
  out->set_track_count(static_cast<std::uint32_t>(tracks.size()));
  out->set_point_count(static_cast<std::uint32_t>(points.size()));
  std::uint32_t counts[4] = {0, 0, 0, 0};
  for (const auto& e : events) ++counts[static_cast<int>(e.kind)];
  out->set_births(counts[static_cast<int>(label::TrackEventKind::kBirth)]);
  out->set_deaths(counts[static_cast<int>(label::TrackEventKind::kDeath)]);
  out->set_splits(counts[static_cast<int>(label::TrackEventKind::kSplit)]);
  out->set_merges(counts[static_cast<int>(label::TrackEventKind::kMerge)]);
  out->set_optimal(optimal);
  const std::size_t n = std::min<std::size_t>(tracks.size(), kMaxTrackSummaries);
  for (std::size_t i = 0; i < n; ++i) {
    v1::TrackSummary* s = out->add_tracks();
    s->set_track_id(tracks[i].id);
    s->set_first_t(static_cast<std::uint32_t>(tracks[i].first_t));
    s->set_last_t(static_cast<std::uint32_t>(tracks[i].last_t));
    s->set_parent_id(tracks[i].parent_id);
  }
}

void csv_to_proto(std::string csv, v1::LabelCsv* out) {
  if (csv.size() > kMaxLabelCsvBytes) {
    const std::size_t cut = csv.rfind('\n', kMaxLabelCsvBytes - 1);
    csv.resize(cut == std::string::npos ? 0 : cut + 1);
    out->set_truncated(true);
  }
  out->set_csv(std::move(csv));
}

}  // namespace fluocast::session
