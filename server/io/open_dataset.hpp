#pragma once
// The io module's entry point: open any supported microscopy file or folder as a core::Dataset.
//
// open_dataset() detects the format from the file's bytes (and, for folders and OIF, from names),
// reads the metadata of every timepoint and, by default, the data of the first one (to find the
// true data maximum, SPEC §1). Later timepoints are read on request through the Dataset's
// TimepointSource, which is thread-safe. Errors name the file's basename, never a full path.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "core/dataset.hpp"
#include "core/result.hpp"

namespace fluocast::io {

class BufferPool;

struct OpenOptions {
  // Largest single timepoint (all channels) a reader may allocate; larger files are refused.
  std::size_t max_volume_bytes = std::size_t{8} << 30;
  // Read timepoint 0 while opening so DatasetInfo::significant_bits reflects the true maximum.
  bool read_first_timepoint = true;
  // Upper bounds on declared axis lengths, checked before anything is allocated.
  int max_channels = 64;
  int max_timepoints = 100000;
  // Which Image of a multi-image file (OME-TIFF) to open.
  int series = 0;
  // A timepoint (all channels) larger than this many bytes is streamed (issue #9 p3): its
  // channels are core::Volume::streamed, read box by box from the file, never whole, where the
  // format allows (OME-Zarr); max_volume_bytes then does not apply. 0 = never stream.
  // DatasetStore sets its host cache budget (a timepoint it could not keep is streamed).
  std::size_t stream_above_bytes = 0;
  // The coarse pyramid levels a streamed timepoint's open pass makes while it reads every voxel
  // (issue #9 p2), all channels together, keep within this many bytes (0 = none): the finest
  // levels over it are not made. fluocast serve sets half the host brick cache, the bound the
  // renderer's own streamed pyramid builds keep.
  std::size_t streamed_levels_bytes = std::size_t{128} << 20;
  // Where a gzip-compressed NRRD whose timepoints are streamed is inflated, once, into a raw
  // cache file that is then streamed (gzip cannot be read in parts). The cache file is reused while
  // the source's size and modification time match. Empty: such files are refused at open.
  // fluocast serve sets <--state-dir>/nrrd-cache.
  std::filesystem::path inflate_cache_dir;
  // All cache files there together (0 = no cap): least recently used copies that no open dataset
  // holds make room for a new one (io/inflate_cache.hpp). fluocast serve sets --nrrd-cache-mb.
  std::uint64_t inflate_cache_max_bytes = 0;
  // Where timepoint buffers come from; null = fresh allocations (DatasetStore sets one).
  std::shared_ptr<BufferPool> buffers;
};

// Formats are recognized from the first bytes (TIFF, OLE2, NRRD) and, for OIF, the extension.
// A folder is a stack of numbered 2D sections or a time series (one file per timepoint).

// `progress` (optional, used only during the call) counts the bytes of the first timepoint read
// and stops the read early when cancelled (ErrorCode::kCancelled; nothing is kept).
class ReadProgress;
core::Result<std::shared_ptr<core::Dataset>> open_dataset(const std::string& path, const OpenOptions& options = {},
                                                          ReadProgress* progress = nullptr);

}  // namespace fluocast::io
