#pragma once
// OME-Zarr v0.4 images (and plain zarr v2 arrays) in a local directory store. An image is one
// multiscale: every resolution level is a ZarrArray with the same t/c axes and smaller x/y/z.
// Reads are boxes of one (level, t, c), so callers that need a brick read only its chunks.
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "core/dataset.hpp"
#include "core/result.hpp"
#include "io/open_dataset.hpp"
#include "io/source_survey.hpp"
#include "io/zarr_array.hpp"

namespace fluocast::io {

class ReadProgress;

struct OmeZarrLevel {
  ZarrArray array;
  glm::ivec3 dims{0};        // x, y, z voxels
  glm::dvec3 voxel_um{1.0};  // physical size of one voxel at this level
};

class OmeZarrImage : public std::enable_shared_from_this<OmeZarrImage> {
 public:
  // `path` is the image group (a folder with .zattrs holding "multiscales"), a bioformats2raw
  // folder holding image groups 0, 1, ... (options.series picks one), or a plain zarr array.
  static core::Result<std::shared_ptr<OmeZarrImage>> open(const std::filesystem::path& path, const OpenOptions& options);

  const core::DatasetInfo& info() const { return info_; }
  const std::vector<OmeZarrLevel>& levels() const { return levels_; }

  // Voxels [origin, origin + size) (x, y, z) of channel c at timepoint t and `level`, x fastest.
  core::Status read_box(int level, int t, int c, glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const;
  // A streamed channel volume of one level (issue #9 p3): no voxels in memory, boxes read
  // through read_box; its range comes from one pass over the level, chunk by chunk (at most
  // kRangePassBytes in memory at once). Errors name the chunk (a truncated or corrupt one).
  // `progress` (may be null) counts the pass's bytes and cancels it between boxes.
  // With `levels`, the pass also makes the channel's coarse pyramid levels (source_survey.hpp)
  // and hands them to `made` (index = level, the finer ones not kept null).
  core::Result<std::shared_ptr<core::Volume>> stream_volume(int level, int t, int c, ReadProgress* progress = nullptr,
                                                            const SurveyLevels& levels = {},
                                                            std::vector<std::shared_ptr<core::Volume>>* made = nullptr) const;
  static constexpr std::size_t kRangePassBytes = std::size_t{2} << 20;
  // The chunk edge of `level` along x, y, z (1 for axes the arrays lack).
  glm::ivec3 chunk_dims(int level) const;
  // A whole channel volume of one level (validated against max_volume_bytes). With `progress`
  // it is read one layer of chunks (along z) at a time, counted and cancellable between layers.
  core::Result<std::shared_ptr<core::Volume>> read_volume(int level, int t, int c,
                                                          const std::shared_ptr<BufferPool>& buffers,
                                                          ReadProgress* progress = nullptr) const;

  std::uint64_t chunks_read() const;

 private:
  OmeZarrImage() = default;
  core::DatasetInfo info_;
  std::vector<OmeZarrLevel> levels_;
  // Index of each axis in the arrays' shape, -1 when the arrays lack it.
  int t_axis_ = -1, c_axis_ = -1, z_axis_ = -1, y_axis_ = -1, x_axis_ = -1;
  std::size_t max_volume_bytes_ = 0;
};

// True when `dir` looks like a zarr store (a .zattrs, .zarray or .zgroup inside).
bool is_zarr_folder(const std::filesystem::path& dir);

}  // namespace fluocast::io
