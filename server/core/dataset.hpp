#pragma once
// A dataset is T timepoints x C channels of Volumes plus metadata. Timepoints are produced by a
// TimepointSource (io readers implement it) so a long series opens with metadata only.
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"
#include "core/volume.hpp"

namespace fluocast::core {

struct ChannelInfo {
  std::string name;
  std::optional<double> excitation_nm;
  std::optional<double> emission_nm;
  glm::vec3 color{1.0f};  // linear RGB in [0,1]
};

struct DatasetInfo {
  std::string name;    // display name (file or folder name, never a full path)
  std::string format;  // "demo", "tiff", "imagej", "ome-tiff", "lsm", "oib", "oif", "nrrd", ...
  glm::ivec3 dims{0};  // x, y, z
  int channel_count = 0;
  int timepoint_count = 0;
  DataType type = DataType::kU8;
  int significant_bits = 0;
  glm::dvec3 voxel_size_um{1.0};
  bool voxel_size_from_file = false;
  std::vector<ChannelInfo> channels;
  double time_interval_s = 0.0;  // 0 = unknown

  std::uint64_t bytes_per_timepoint() const;
  std::uint64_t total_bytes() const { return bytes_per_timepoint() * static_cast<std::uint64_t>(timepoint_count); }
};

// All channels of one timepoint, immutable once loaded (shared by every session that shows it).
struct Timepoint {
  int index = 0;
  std::vector<std::shared_ptr<const Volume>> channels;
  // Coarser resolution levels stored in the file (OME-Zarr multiscales), finest first, each with
  // every channel; empty when the file has none (the renderer then builds its own pyramid).
  std::vector<std::vector<std::shared_ptr<const Volume>>> levels;
};

class TimepointSource {
 public:
  virtual ~TimepointSource() = default;
  // Reads timepoint t (0-based) from storage. Called off the render thread; must be thread-safe.
  virtual Result<std::shared_ptr<const Timepoint>> read(int t) = 0;
};

// Metadata plus access to timepoints. Keeps the most recently used timepoint alive; the io
// module's DatasetStore adds the LRU host cache and prefetching on top.
class Dataset {
 public:
  Dataset(DatasetInfo info, std::unique_ptr<TimepointSource> source);
  // A dataset whose timepoints are already in memory (demo data, tests, derived channels).
  static std::shared_ptr<Dataset> from_timepoints(DatasetInfo info, std::vector<std::shared_ptr<const Timepoint>> tps);

  const DatasetInfo& info() const { return info_; }
  Result<std::shared_ptr<const Timepoint>> timepoint(int t);

 private:
  DatasetInfo info_;
  std::unique_ptr<TimepointSource> source_;
  std::mutex mutex_;
  std::shared_ptr<const Timepoint> last_;
};

// SPEC §1 channel colors: from the excitation wavelength when known, else by channel count.
glm::vec3 color_for_excitation(double excitation_nm);
glm::vec3 default_channel_color(int channel_index, int channel_count);

}  // namespace fluocast::core
