// `fluocast brainbow`: Synthetic Brainbow labels of one channel (issue #8 item 6) as a 32-bit label
// TIFF (0 = background, IDs renumbered 1..K in raster order of first appearance) with the dataset's
// voxel size, and optionally the component table as CSV. Parsing is label::parse_brainbow_command.
#include <chrono>
#include <cstdio>
#include <ostream>
#include <string>

#include "app/batch_support.hpp"
#include "app/commands.hpp"
#include "io/tiff_writer.hpp"
#include "label/batch.hpp"
#include "label/components.hpp"

namespace fluocast::app {

namespace {

constexpr const char* kBrainbowUsage =
    "usage: fluocast brainbow --dataset PATH --channel K --out labels.tif [options]\n"
    "Synthetic Brainbow (thesis ch. 5): random IDs merged along structure into a 32-bit label TIFF\n"
    "(0 = background, IDs 1..K) with the dataset's dimensions and voxel size.\n"
    "  --dataset PATH         a microscopy file or folder (TIFF, OME-TIFF, LSM, OIB/OIF, NRRD)\n"
    "  --channel K            channel to label (required)\n"
    "  --timepoint T          timepoint (default 0)\n"
    "  --seed S               random seed; a seed gives the same labels on CPU and GPU (default 1)\n"
    "  --threshold R          normalized intensity below which voxels are background (default 0.1)\n"
    "  --preset thesis|cells|tracking  merge passes: thesis = gradient sigma 0.5 x 200, then sigma 1.0 x 200\n"
    "                         with size 100 (Fig. 5.7, default); cells = the cell measure (Fig. 5.14);\n"
    "                         tracking = whole cells, solid or dim (what track uses)\n"
    "  --pass SPEC            one merge pass, repeatable, replaces the preset, e.g.\n"
    "                         gradient:sigma=0.5:iterations=200[:size=100]\n"
    "                         cell:t1=1:k1=0.2:k2=0.7:t3=0:k3=0.4:k4=0.7:iterations=60[:size=60]\n"
    "                         constant:iterations=N (plain ID propagation)\n"
    "  --cpu                  use the CPU engine instead of the GPU (same result for a seed)\n"
    "  --components-csv FILE  also write per-component statistics (voxels, um^3, centroid, bbox,\n"
    "                         intensity) as CSV\n"
    "  --out FILE             the label TIFF (written atomically)\n"
    "exit status: 0 done, 1 bad input or failure, 2 usage error\n";

}  // namespace

int run_brainbow(Args args, std::ostream& out, std::ostream& err) {
  if (wants_help(args)) {
    out << kBrainbowUsage;
    return 0;
  }
  auto command = label::parse_brainbow_command(args);
  if (!command) {
    err << "fluocast brainbow: " << command.error().message << " (see fluocast brainbow --help)\n";
    return 2;
  }
  const auto started = std::chrono::steady_clock::now();
  auto loaded = load_channel(command->dataset, command->channel, command->timepoint);
  if (!loaded) {
    err << "fluocast brainbow: " << loaded.error().message << "\n";
    return 1;
  }
  core::Result<HeadlessGl> gl = HeadlessGl{};
  if (!command->cpu) {
    gl = create_headless_gl();
    if (!gl) {
      err << "fluocast brainbow: " << gl.error().message << " (--cpu runs without a GPU)\n";
      return 1;
    }
  }
  auto labels = label::brainbow_labels(*loaded->volume, command->params, command->cpu ? nullptr : gl->shaders.get());
  if (!labels) {
    err << "fluocast brainbow: " << labels.error().message << "\n";
    return 1;
  }
  label::LabelVolume compact = label::compact_ids(*labels);
  compact.spacing_um = loaded->dataset->info().voxel_size_um;
  auto table = label::analyze_components(compact, loaded->volume.get());
  if (!table) {
    err << "fluocast brainbow: " << table.error().message << "\n";
    return 1;
  }
  if (auto written = io::write_tiff_labels(command->out, compact.dims, compact.spacing_um, compact.ids); !written) {
    err << "fluocast brainbow: " << written.error().message << "\n";
    return 1;
  }
  if (!command->components_csv.empty()) {
    if (auto written = write_text_file(command->components_csv, label::components_csv(*table)); !written) {
      err << "fluocast brainbow: " << written.error().message << "\n";
      return 1;
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  char line[256];
  std::snprintf(line, sizeof line, "%zu components, %llu foreground voxels, %s engine, %.2f s\n", table->count(),
                static_cast<unsigned long long>(table->foreground_voxels), command->cpu ? "CPU" : "GPU", seconds);
  out << line;
  return 0;
}

}  // namespace fluocast::app
