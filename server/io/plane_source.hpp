#pragma once
// Reads timepoints whose planes are TIFF pages: one (file, IFD, sample) per (t, c, z). Every
// TIFF-based format (plain stacks, section folders, ImageJ, OME-TIFF, LSM, OIB/OIF) describes
// its layout this way, so decoding and validation live in one place. Reduced resolutions in
// SubIFDs (pyramidal OME-TIFF) are read along with each timepoint.
#include <cstdint>
#include <memory>
#include <vector>

#include "core/dataset.hpp"
#include "io/buffer_pool.hpp"
#include "io/read_progress.hpp"
#include "io/tiff_file.hpp"

namespace fluocast::io {

struct PlaneRef {
  int file = 0;
  std::uint64_t ifd_offset = 0;  // 0 with ifd_index >= 0: look the page up by index
  int ifd_index = -1;
  int sample = 0;
};

// A reduced resolution stored in every plane's SubIFDs (pyramidal OME-TIFF): entry `sub_ifd` of
// the SubIFDs tag of each page in TiffLayout::planes, `width` x `height`, same depth.
inline constexpr int kMaxSubIfds = 16;  // reduced resolutions read per page

struct TiffLevel {
  int sub_ifd = 0;
  int width = 0;
  int height = 0;
};

struct TiffLayout {
  std::vector<TiffInput> files;
  std::vector<PlaneRef> planes;  // index ((t * C) + c) * Z + z
  std::vector<TiffLevel> levels;  // finest first; read into Timepoint::levels
};

// A timepoint over `stream_above_bytes` (0 = never) is streamed (issue #9 p3): its channels are
// core::Volume::streamed, reading boxes plane by plane (each page decoded whole, any codec, into
// a small plane cache), so the timepoint never has to fit in memory; its range comes from one
// pass over the planes, and reduced resolutions are read only when they fit half of that much
// (without any in the file, that pass makes the coarse levels that fit streamed_levels_bytes).
class TiffPlaneSource final : public ProgressiveSource {
 public:
  TiffPlaneSource(core::DatasetInfo info, TiffLayout layout, std::size_t max_volume_bytes,
                  std::shared_ptr<BufferPool> buffers = nullptr, std::size_t stream_above_bytes = 0,
                  std::size_t streamed_levels_bytes = 0);
  // Counts every page's bytes and stops between pages when cancelled.
  core::Result<std::shared_ptr<const core::Timepoint>> read_reporting(int t, ReadProgress* progress) override;

 private:
  core::Result<std::shared_ptr<const core::Timepoint>> read_streamed(int t, ReadProgress* progress);
  // Decodes timepoint t's planes (of `level`, or the full resolution when null) into `volumes`
  // (one per channel, `dims`).
  core::Status read_planes(int t, const TiffLevel* level, glm::ivec3 dims,
                           const std::vector<std::shared_ptr<core::Volume>>& volumes,
                           ReadProgress* progress = nullptr) const;

  core::DatasetInfo info_;
  TiffLayout layout_;
  std::size_t max_volume_bytes_;
  std::shared_ptr<BufferPool> buffers_;
  std::size_t stream_above_bytes_;
  std::size_t streamed_levels_bytes_;  // OpenOptions::streamed_levels_bytes (levels made by the open pass)
  std::shared_ptr<const TiffLayout> shared_layout_;  // the layout streamed channels read through
};

}  // namespace fluocast::io
