#pragma once
// What every format reader returns before open_dataset() turns it into a core::Dataset:
// metadata for all timepoints and a source that reads any one timepoint on request.
#include <filesystem>
#include <memory>
#include <optional>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "io/open_dataset.hpp"

namespace fluocast::io {

struct ReaderOutput {
  core::DatasetInfo info;
  std::unique_ptr<core::TimepointSource> source;
  // Bits the file says carry data (OIB ValidBitCounts, LSM 12-bit); used when the data fits.
  std::optional<int> declared_bits;
};

core::Result<ReaderOutput> read_tiff_family(const std::filesystem::path& path, const OpenOptions& options);
core::Result<ReaderOutput> read_oib(const std::filesystem::path& path, const OpenOptions& options);
core::Result<ReaderOutput> read_oif(const std::filesystem::path& path, const OpenOptions& options);
core::Result<ReaderOutput> read_nrrd(const std::filesystem::path& path, const OpenOptions& options);
// OME-Zarr image group, bioformats2raw folder or plain zarr v2 array (a folder with .zattrs/.zarray).
core::Result<ReaderOutput> read_ome_zarr(const std::filesystem::path& path, const OpenOptions& options);
core::Result<ReaderOutput> read_folder(const std::filesystem::path& path, const OpenOptions& options);
// Any single file (format detected from its first bytes and name).
core::Result<ReaderOutput> read_file(const std::filesystem::path& path, const OpenOptions& options);

// Fills channel colors (SPEC §1: excitation first, then an explicit file color, then by count)
// and default names for channels the file did not describe.
void finish_channels(core::DatasetInfo& info, const std::vector<std::optional<glm::vec3>>& file_colors = {});

// Sets voxel_size_um/voxel_size_from_file from optional per-axis sizes: x and y must be valid,
// and z too unless the volume has one slice; otherwise (1,1,1), flagged as defaulted.
void set_voxel_size(core::DatasetInfo& info, std::optional<double> x_um, std::optional<double> y_um,
                    std::optional<double> z_um);

}  // namespace fluocast::io
