// tiled_brainbow_bench [--dims WxHxD] [--cells NXxNYxNZ] [--cores 32,64] [--halos 2,4,8] [--out file.json]
// Synthetic Brainbow tile by tile (label/tiled_brainbow, issue #9 p5) on the CPU engine against the
// whole-volume run of the same seed on touching cells: run time, component count, voxel-weighted
// matched IoU against the whole run and mean IoU against the true cells, for each tile core and
// halo; with the whole run under another seed (how much the seed alone moves the result) and the
// former stand-in of a streamed channel (connected components of the foreground, no ID merging:
// what RunBrainbow answered before) as references.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "label/brainbow.hpp"
#include "label/components.hpp"
#include "label/tiled_brainbow.hpp"
#include "synthetic_cells.hpp"

using namespace fluocast;
using namespace fluocast::label;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::vector<int> parse_list(const std::string& s) {
  std::vector<int> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) out.push_back(std::stoi(item));
  return out;
}


std::size_t distinct(const LabelVolume& labels) {
  std::map<std::uint32_t, bool> seen;
  for (auto id : labels.ids)
    if (id) seen[id] = true;
  return seen.size();
}

}  // namespace

int main(int argc, char** argv) {
  glm::ivec3 dims{160, 160, 48}, cells{13, 13, 3};
  std::vector<int> cores{32, 64}, halos{1, 2, 4, 8, 16};
  std::string out_path = "tiled_brainbow_bench.json";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--dims") std::sscanf(v.c_str(), "%dx%dx%d", &dims.x, &dims.y, &dims.z);
    else if (a == "--cells") std::sscanf(v.c_str(), "%dx%dx%d", &cells.x, &cells.y, &cells.z);
    else if (a == "--cores") cores = parse_list(v);
    else if (a == "--halos") halos = parse_list(v);
    else if (a == "--out") out_path = v;
  }
  auto scene = reference::make_touching_cells(dims, cells.x, cells.y, cells.z, 3);
  scene.noise_amplitude = 0.04;
  const auto rendered = reference::render_cells(scene);
  const auto channel = std::make_shared<const core::Volume>(rendered.volume);
  BrainbowParams params;
  params.seed = 3;
  params.passes = reference::cell_scene_passes();

  std::ostringstream json;
  json << "{\n  \"dims\": [" << dims.x << ", " << dims.y << ", " << dims.z << "], \"cells\": " << scene.cells.size()
       << ", \"engine\": \"cpu\",\n";
  auto t0 = Clock::now();
  auto whole = run_brainbow_cpu(*channel, params);
  const double whole_s = seconds_since(t0);
  if (!whole) {
    std::fprintf(stderr, "whole run: %s\n", whole.error().message.c_str());
    return 1;
  }
  const LabelVolume whole_ids = compact_ids(*whole);
  const auto whole_truth = reference::match_to_truth(whole_ids, rendered.truth);
  std::printf("whole run: %.2f s, %zu components (%zu cells), IoU vs cells %.3f\n", whole_s, whole_truth.label_count,
              whole_truth.truth_count, whole_truth.mean_iou);
  json << "  \"whole\": {\"seconds\": " << whole_s << ", \"components\": " << whole_truth.label_count
       << ", \"iou_vs_cells\": " << whole_truth.mean_iou << "},\n";

  BrainbowParams reseeded = params;
  reseeded.seed = 103;
  auto other = run_brainbow_cpu(*channel, reseeded);
  if (!other) return 1;
  const LabelVolume other_ids = compact_ids(*other);
  const double reseeded_agreement = reference::weighted_matched_iou(other_ids, whole_ids);
  std::printf("whole run, another seed: %zu components, weighted IoU vs the whole run %.3f\n", distinct(other_ids),
              reseeded_agreement);
  json << "  \"whole_other_seed\": {\"components\": " << distinct(other_ids) << ", \"weighted_iou_vs_whole\": "
       << reseeded_agreement << "},\n";

  // Before: what RunBrainbow answered on a streamed channel (components of the foreground).
  t0 = Clock::now();
  auto mask = threshold_mask(*channel, params.foreground_threshold);
  auto standin = connected_components(*mask, Connectivity::k26);
  const double standin_s = seconds_since(t0);
  if (!standin) return 1;
  const auto standin_truth = reference::match_to_truth(*standin, rendered.truth);
  const double standin_agreement = reference::weighted_matched_iou(*standin, whole_ids);
  std::printf("stand-in (foreground components): %.3f s, %zu components, weighted IoU vs whole %.3f, IoU vs cells %.3f\n",
              standin_s, standin_truth.label_count, standin_agreement, standin_truth.mean_iou);
  json << "  \"threshold_standin\": {\"seconds\": " << standin_s << ", \"components\": " << standin_truth.label_count
       << ", \"weighted_iou_vs_whole\": " << standin_agreement << ", \"iou_vs_cells\": " << standin_truth.mean_iou
       << "},\n  \"tiled\": [\n";

  bool first = true;
  for (const int core : cores)
    for (const int halo : halos) {
      TiledBrainbowOptions options;
      options.tile_core = core;
      options.halo = halo;
      t0 = Clock::now();
      auto tiled = tiled_brainbow_cpu(channel, params, options);
      const double s = seconds_since(t0);
      if (!tiled) {
        std::fprintf(stderr, "tiles %d halo %d: %s\n", core, halo, tiled.error().message.c_str());
        return 1;
      }
      LabelVolume ids(dims, glm::dvec3(1.0));
      tiled->labels->read_box({0, 0, 0}, dims, ids.ids);
      const double agreement = reference::weighted_matched_iou(ids, whole_ids);
      const auto truth = reference::match_to_truth(ids, rendered.truth);
      std::printf("tiles %3d halo %2d: %.2f s (whole %.2f), %zu tiles, %zu components (whole %zu), weighted IoU vs whole "
                  "%.3f, IoU vs cells %.3f, %zu merges, %zu KiB bookkeeping, %zu voxels read\n",
                  core, halo, s, whole_s, tiled->tiles, tiled->table.count(), whole_truth.label_count, agreement,
                  truth.mean_iou, tiled->merges, tiled->peak_bookkeeping_bytes >> 10, tiled->voxels_read);
      json << (first ? "" : ",\n") << "    {\"core\": " << core << ", \"halo\": " << halo << ", \"seconds\": " << s
           << ", \"tiles\": " << tiled->tiles << ", \"components\": " << tiled->table.count()
           << ", \"weighted_iou_vs_whole\": " << agreement << ", \"iou_vs_cells\": " << truth.mean_iou
           << ", \"merges\": " << tiled->merges << ", \"peak_bookkeeping_bytes\": " << tiled->peak_bookkeeping_bytes
           << ", \"voxels_read\": " << tiled->voxels_read << "}";
      first = false;
    }
  json << "\n  ]\n}\n";
  std::ofstream(out_path) << json.str();
  std::printf("wrote %s\n", out_path.c_str());
  return 0;
}
