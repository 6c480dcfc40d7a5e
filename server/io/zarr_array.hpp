#pragma once
// One zarr v2 array in a local directory store: its metadata and on-demand reads of any box,
// chunk by chunk, so a region costs only the chunks it touches (the whole array never has to be
// in memory). Chunks are decoded with blosc, zstd or zlib (gzip/zlib); a missing chunk file holds
// fill_value; a chunk that does not decode to exactly its declared size is an error naming the
// chunk key (never a path). Thread-safe: reads share nothing mutable but the counters.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/result.hpp"
#include "io/zarr_metadata.hpp"

namespace fluocast::io {

class ZarrArray {
 public:
  // Reads and validates `dir`/.zarray. `label` names the array in errors ("0", "scale1").
  static core::Result<ZarrArray> open(const std::filesystem::path& dir, std::string label);

  const ZarrArrayMeta& meta() const { return meta_; }
  int rank() const { return static_cast<int>(meta_.shape.size()); }

  // Copies the box [origin, origin + size) into `out`, dense in C order (last axis fastest) of
  // `size`, in native byte order. out.size() must be the box's element count times item bytes.
  core::Status read_box(std::span<const std::int64_t> origin, std::span<const std::int64_t> size,
                        std::span<std::byte> out) const;

  // One chunk decoded (fill_value when its file is missing), native byte order.
  core::Status read_chunk(std::span<const std::int64_t> chunk_index, std::vector<std::byte>& out) const;

  // Counters for tests: chunk files decoded and chunks answered by fill_value.
  std::uint64_t chunks_read() const { return chunks_read_->load(); }
  std::uint64_t chunks_missing() const { return chunks_missing_->load(); }

 private:
  ZarrArray() = default;
  std::string chunk_key(std::span<const std::int64_t> chunk_index) const;
  // Fills bytes [first, end) of `out` (the whole decoded chunk's size) with the chunk's: only
  // those are read from an uncompressed chunk, a compressed one is decoded whole (through
  // `compressed`, scratch reused by the caller).
  core::Status read_chunk_part(std::span<const std::int64_t> chunk_index, std::span<std::byte> out, std::size_t first,
                               std::size_t end, std::vector<std::byte>& compressed) const;

  std::filesystem::path dir_;
  std::string label_;
  ZarrArrayMeta meta_;
  // Shared so the array stays movable (Result<ZarrArray>).
  std::shared_ptr<std::atomic<std::uint64_t>> chunks_read_ = std::make_shared<std::atomic<std::uint64_t>>(0);
  std::shared_ptr<std::atomic<std::uint64_t>> chunks_missing_ = std::make_shared<std::atomic<std::uint64_t>>(0);
};

// Decodes one compressed chunk into exactly out.size() bytes (exposed for tests and fuzzing).
core::Status decode_zarr_chunk(ZarrCompressor compressor, std::span<const std::byte> in, std::span<std::byte> out);

}  // namespace fluocast::io
