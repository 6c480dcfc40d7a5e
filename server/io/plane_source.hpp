#pragma once
// Reads timepoints whose planes are TIFF pages: one (file, IFD, sample) per (t, c, z). Every
// TIFF-based format (plain stacks, section folders, ImageJ, OME-TIFF, LSM, OIB/OIF) describes
// its layout this way, so decoding and validation live in one place.
#include <cstdint>
#include <vector>

#include "core/dataset.hpp"
#include "io/buffer_pool.hpp"
#include "io/tiff_file.hpp"

namespace fluocast::io {

struct PlaneRef {
  int file = 0;
  std::uint64_t ifd_offset = 0;  // 0 with ifd_index >= 0: look the page up by index
  int ifd_index = -1;
  int sample = 0;
};

struct TiffLayout {
  std::vector<TiffInput> files;
  std::vector<PlaneRef> planes;  // index ((t * C) + c) * Z + z
};

class TiffPlaneSource final : public core::TimepointSource {
 public:
  TiffPlaneSource(core::DatasetInfo info, TiffLayout layout, std::size_t max_volume_bytes,
                  std::shared_ptr<BufferPool> buffers = nullptr);
  core::Result<std::shared_ptr<const core::Timepoint>> read(int t) override;

 private:
  core::DatasetInfo info_;
  TiffLayout layout_;
  std::size_t max_volume_bytes_;
  std::shared_ptr<BufferPool> buffers_;
};

}  // namespace fluocast::io
