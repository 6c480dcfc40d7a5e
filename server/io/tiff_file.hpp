#pragma once
// A TIFF opened through libtiff, read-only. The TIFF* lives in a unique_ptr with a deleter;
// libtiff's errors and warnings are captured per handle (TIFFOpenOptions, libtiff >= 4.5) and
// returned in Result messages instead of being printed on stderr. A TiffFile is used by one
// thread at a time; readers open one per read so timepoints can be read concurrently.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/result.hpp"
#include "core/volume.hpp"

struct tiff;

namespace fluocast::io {

using Bytes = std::vector<std::byte>;
using SharedBytes = std::shared_ptr<const Bytes>;

// Where a TIFF's bytes live: a file on disk, or a buffer produced on demand (an OIB stream).
struct TiffInput {
  std::filesystem::path path;                          // used when load is empty
  std::function<core::Result<SharedBytes>()> load;     // in-memory TIFF
  std::string name;                                    // shown in messages (basename or stream name)
};

// One IFD's layout, as far as reading pixels is concerned.
struct TiffPage {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint16_t samples = 1;
  std::uint16_t bits = 8;
  std::uint16_t sample_format = 1;  // SAMPLEFORMAT_UINT
  std::uint16_t planar = 1;         // PLANARCONFIG_CONTIG
  std::uint16_t compression = 1;
  std::uint16_t photometric = 1;
  std::uint32_t subfile_type = 0;
  bool tiled = false;
  std::string description;
  std::optional<double> x_resolution;  // pixels per resolution unit
  std::optional<double> y_resolution;
  std::uint16_t resolution_unit = 2;   // RESUNIT_INCH is the TIFF default

  // The voxel type this page maps to, or an error for layouts we do not read (1-bit, signed...).
  core::Result<core::DataType> data_type() const;
};

class TiffFile {
 public:
  // max_alloc_bytes bounds any single allocation libtiff makes for this handle.
  static core::Result<TiffFile> open(const TiffInput& input, std::size_t max_alloc_bytes = std::size_t{1} << 31);
  TiffFile(TiffFile&&) noexcept;
  TiffFile& operator=(TiffFile&&) noexcept;
  ~TiffFile();

  const std::string& name() const;
  bool big_tiff() const;
  // Offsets of every IFD in the main chain, in order (walks the chain once; libtiff guards
  // against loops). Readers keep these and jump straight to a page with set_directory_offset.
  core::Result<std::vector<std::uint64_t>> directory_offsets(int max_directories);
  // The same walk, also describing every page (one pass over the IFDs instead of two).
  core::Result<std::vector<std::pair<std::uint64_t, TiffPage>>> pages(int max_directories);
  std::uint64_t current_directory_offset() const;
  core::Status set_directory_offset(std::uint64_t offset);
  core::Status set_directory(int index);
  core::Result<TiffPage> page();  // the current directory
  // Offsets in the current directory's SubIFDs tag (pyramidal OME-TIFF keeps its reduced
  // resolutions there, finest first); empty when it has none. At most `max_count`.
  core::Result<std::vector<std::uint64_t>> sub_ifd_offsets(int max_count);
  // Raw bytes of an unknown (anonymous) tag of the current directory, e.g. CZ_LSMINFO.
  std::optional<std::span<const std::byte>> tag_bytes(std::uint32_t tag);

  // Decodes the current page (strips or tiles, any libtiff codec) and scatters sample s into
  // outputs[s] (width*height*bytes each, row-major); null outputs are skipped.
  core::Status read_page(const TiffPage& page, std::span<std::byte* const> outputs);

  // An error naming this file plus libtiff's captured message, if any.
  core::Error error(core::ErrorCode code, const std::string& what) const;

  struct State;

 private:
  struct Closer { void operator()(tiff* t) const; };
  TiffFile(std::unique_ptr<State> state, std::unique_ptr<tiff, Closer> tif);
  std::unique_ptr<State> state_;  // stable address: libtiff's handlers point at it
  std::unique_ptr<tiff, Closer> tif_;
};

// True when the first bytes are a classic or BigTIFF header.
bool has_tiff_signature(std::span<const std::byte> head);

}  // namespace fluocast::io
