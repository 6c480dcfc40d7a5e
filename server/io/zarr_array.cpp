#include "io/zarr_array.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <memory>
#include <system_error>

#include <blosc.h>
#include <zlib.h>
#include <zstd.h>
#include <zstd_errors.h>

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kMaxMetadataBytes = std::size_t{16} << 20;

core::Error corrupt(const std::string& message) { return core::make_error(core::ErrorCode::kCorruptData, message); }

core::Result<std::string> read_text(const fs::path& path, const std::string& what) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) return core::make_error(core::ErrorCode::kNotFound, what + " is missing");
  if (size > kMaxMetadataBytes) return corrupt(what + " is larger than 16 MiB");
  std::ifstream in(path, std::ios::binary);
  std::string text(static_cast<std::size_t>(size), '\0');
  if (!in.read(text.data(), static_cast<std::streamsize>(text.size()))) return corrupt(what + " cannot be read");
  return text;
}

template <typename T>
void fill_with(std::span<std::byte> out, T value) {
  T* p = reinterpret_cast<T*>(out.data());
  std::fill(p, p + out.size() / sizeof(T), value);
}

void swap_bytes(std::span<std::byte> data, std::size_t item) {
  for (std::size_t i = 0; i + item <= data.size(); i += item) std::reverse(data.begin() + i, data.begin() + i + item);
}

core::Status inflate_exact(std::span<const std::byte> in, std::span<std::byte> out) {
  z_stream z{};
  if (inflateInit2(&z, 32 + MAX_WBITS) != Z_OK) return core::make_error(core::ErrorCode::kInternal, "cannot start zlib");
  std::unique_ptr<z_stream, int (*)(z_stream*)> guard(&z, inflateEnd);
  z.next_in = reinterpret_cast<Bytef*>(const_cast<std::byte*>(in.data()));
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = inflate(&z, Z_FINISH);
  if (rc == Z_STREAM_END) {
    if (z.total_out != out.size()) return corrupt("decodes to " + std::to_string(z.total_out) + " bytes, expected " + std::to_string(out.size()));
    return {};
  }
  if (rc == Z_BUF_ERROR && z.avail_out == 0) return corrupt("decodes to more than the declared chunk size");
  if (rc == Z_BUF_ERROR || (rc == Z_OK && z.avail_in == 0)) return corrupt("the compressed data is truncated");
  return corrupt("the compressed data is corrupt");
}

}  // namespace

core::Status decode_zarr_chunk(ZarrCompressor compressor, std::span<const std::byte> in, std::span<std::byte> out) {
  switch (compressor) {
    case ZarrCompressor::kRaw:
      if (in.size() != out.size()) {
        return corrupt("holds " + std::to_string(in.size()) + " bytes, expected " + std::to_string(out.size()));
      }
      std::memcpy(out.data(), in.data(), out.size());
      return {};
    case ZarrCompressor::kBlosc: {
      std::size_t nbytes = 0;
      if (in.size() < BLOSC_MIN_HEADER_LENGTH || blosc_cbuffer_validate(in.data(), in.size(), &nbytes) != 0) {
        return corrupt("is not a valid blosc buffer (truncated or corrupt)");
      }
      if (nbytes != out.size()) {
        return corrupt("decodes to " + std::to_string(nbytes) + " bytes, expected " + std::to_string(out.size()));
      }
      const int got = blosc_decompress_ctx(in.data(), out.data(), out.size(), 1);
      if (got < 0 || static_cast<std::size_t>(got) != out.size()) return corrupt("blosc data is corrupt");
      return {};
    }
    case ZarrCompressor::kZstd: {
      const std::size_t got = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
      if (ZSTD_isError(got)) {
        if (ZSTD_getErrorCode(got) == ZSTD_error_dstSize_tooSmall) return corrupt("decodes to more than the declared chunk size");
        return corrupt(std::string("zstd data is truncated or corrupt (") + ZSTD_getErrorName(got) + ")");
      }
      if (got != out.size()) return corrupt("decodes to " + std::to_string(got) + " bytes, expected " + std::to_string(out.size()));
      return {};
    }
    case ZarrCompressor::kGzip:
    case ZarrCompressor::kZlib:
      return inflate_exact(in, out);
  }
  return corrupt("unknown compressor");
}

core::Result<ZarrArray> ZarrArray::open(const fs::path& dir, std::string label) {
  auto text = read_text(dir / ".zarray", "array \"" + label + "\": .zarray");
  if (!text) return text.error();
  auto meta = parse_zarray(text.value());
  if (!meta) return core::make_error(meta.error().code, "array \"" + label + "\": " + meta.error().message);
  ZarrArray array;
  array.dir_ = dir;
  array.label_ = std::move(label);
  array.meta_ = std::move(meta.value());
  return array;
}

std::string ZarrArray::chunk_key(std::span<const std::int64_t> index) const {
  std::string key;
  for (std::size_t i = 0; i < index.size(); ++i) {
    if (i) key += meta_.dimension_separator;
    key += std::to_string(index[i]);
  }
  return key;
}

core::Status ZarrArray::read_chunk(std::span<const std::int64_t> index, std::vector<std::byte>& out) const {
  out.resize(static_cast<std::size_t>(meta_.chunk_elements()) * meta_.item_bytes());
  std::vector<std::byte> compressed;
  return read_chunk_part(index, out, 0, out.size(), compressed);
}

core::Status ZarrArray::read_chunk_part(std::span<const std::int64_t> index, std::span<std::byte> out, std::size_t first,
                                        std::size_t end, std::vector<std::byte>& compressed) const {
  const std::size_t bytes = out.size();
  const std::string key = chunk_key(index);
  const fs::path file = dir_ / key;
  std::error_code ec;
  const auto file_bytes = fs::file_size(file, ec);
  if (ec) {
    // Zarr leaves chunks that hold only fill_value unwritten.
    if (fs::exists(file, ec)) return corrupt("array \"" + label_ + "\" chunk " + key + " cannot be read");
    chunks_missing_->fetch_add(1);
    const std::span<std::byte> part = out.subspan(first, end - first);
    switch (meta_.type) {
      case core::DataType::kU8: fill_with(part, static_cast<std::uint8_t>(meta_.fill_value)); break;
      case core::DataType::kU16: fill_with(part, static_cast<std::uint16_t>(meta_.fill_value)); break;
      case core::DataType::kF32: fill_with(part, static_cast<float>(meta_.fill_value)); break;
    }
    return {};
  }
  std::ifstream in(file, std::ios::binary);
  if (meta_.compressor == ZarrCompressor::kRaw) {
    // Uncompressed: only the bytes the box needs, straight into place (no staging copy).
    if (file_bytes != bytes) {
      return corrupt("array \"" + label_ + "\" chunk " + key + " (raw) holds " + std::to_string(file_bytes) +
                     " bytes, expected " + std::to_string(bytes));
    }
    in.seekg(static_cast<std::streamoff>(first));
    if (!in.read(reinterpret_cast<char*>(out.data() + first), static_cast<std::streamsize>(end - first))) {
      return corrupt("array \"" + label_ + "\" chunk " + key + " cannot be read");
    }
    if (meta_.big_endian) swap_bytes(out.subspan(first, end - first), meta_.item_bytes());
    chunks_read_->fetch_add(1);
    return {};
  }
  // Compressed chunks never legitimately exceed about their raw size; refuse absurd files.
  if (file_bytes > bytes * 2 + (std::size_t{1} << 20)) {
    return corrupt("array \"" + label_ + "\" chunk " + key + " is far larger than its declared size");
  }
  compressed.resize(static_cast<std::size_t>(file_bytes));  // reused chunk after chunk
  if (!in.read(reinterpret_cast<char*>(compressed.data()), static_cast<std::streamsize>(compressed.size()))) {
    return corrupt("array \"" + label_ + "\" chunk " + key + " cannot be read");
  }
  if (auto s = decode_zarr_chunk(meta_.compressor, compressed, out); !s) {
    return corrupt("array \"" + label_ + "\" chunk " + key + " (" + zarr_compressor_name(meta_.compressor) + ") " +
                   s.error().message);
  }
  if (meta_.big_endian) swap_bytes(out, meta_.item_bytes());
  chunks_read_->fetch_add(1);
  return {};
}

core::Status ZarrArray::read_box(std::span<const std::int64_t> origin, std::span<const std::int64_t> size,
                                 std::span<std::byte> out) const {
  const int n = rank();
  if (static_cast<int>(origin.size()) != n || static_cast<int>(size.size()) != n) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "box rank does not match the array");
  }
  std::uint64_t elements = 1;
  for (int a = 0; a < n; ++a) {
    if (origin[a] < 0 || size[a] <= 0 || origin[a] + size[a] > meta_.shape[a]) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "box outside the array");
    }
    elements *= static_cast<std::uint64_t>(size[a]);
  }
  const std::size_t item = meta_.item_bytes();
  if (out.size() != elements * item) return core::make_error(core::ErrorCode::kInvalidArgument, "box buffer size mismatch");

  std::vector<std::int64_t> first(n), last(n), chunk(n);
  for (int a = 0; a < n; ++a) {
    first[a] = origin[a] / meta_.chunks[a];
    last[a] = (origin[a] + size[a] - 1) / meta_.chunks[a];
    chunk[a] = first[a];
  }
  // One chunk at a time, its buffer reused and never zeroed: every byte copied out is read first.
  const std::size_t chunk_bytes = static_cast<std::size_t>(meta_.chunk_elements()) * item;
  const auto decoded_storage = std::make_unique_for_overwrite<std::byte[]>(chunk_bytes);
  const std::span<std::byte> decoded(decoded_storage.get(), chunk_bytes);
  std::vector<std::byte> compressed;
  std::vector<std::int64_t> lo(n), hi(n), row(n);
  const auto chunk_offset = [&](const std::vector<std::int64_t>& at) {  // element offset inside the chunk
    std::size_t offset = 0;
    for (int a = 0; a < n; ++a) {
      offset = offset * static_cast<std::size_t>(meta_.chunks[a]) + static_cast<std::size_t>(at[a] - chunk[a] * meta_.chunks[a]);
    }
    return offset;
  };
  while (true) {
    for (int a = 0; a < n; ++a) {
      const std::int64_t start = chunk[a] * meta_.chunks[a];
      lo[a] = std::max(origin[a], start);
      hi[a] = std::min(origin[a] + size[a], start + meta_.chunks[a]);
    }
    // The chunk's bytes from the box's first element in it to its last (an apron a few planes
    // thick needs only those planes of an uncompressed chunk).
    for (int a = 0; a < n; ++a) row[a] = hi[a] - 1;
    const std::size_t last_element = chunk_offset(row);
    const std::size_t first_element = chunk_offset(lo);
    if (auto s = read_chunk_part(chunk, decoded, first_element * item, (last_element + 1) * item, compressed); !s) return s;
    // Copy runs along the last axis; `row` walks the other axes of the intersection.
    for (int a = 0; a < n; ++a) row[a] = lo[a];
    const std::size_t run = static_cast<std::size_t>(hi[n - 1] - lo[n - 1]) * item;
    while (true) {
      std::size_t src = 0, dst = 0;
      for (int a = 0; a < n; ++a) {
        src = src * static_cast<std::size_t>(meta_.chunks[a]) + static_cast<std::size_t>(row[a] - chunk[a] * meta_.chunks[a]);
        dst = dst * static_cast<std::size_t>(size[a]) + static_cast<std::size_t>(row[a] - origin[a]);
      }
      std::memcpy(out.data() + dst * item, decoded.data() + src * item, run);
      int a = n - 2;
      for (; a >= 0; --a) {
        if (++row[a] < hi[a]) break;
        row[a] = lo[a];
      }
      if (a < 0) break;
    }
    int a = n - 1;
    for (; a >= 0; --a) {
      if (++chunk[a] <= last[a]) break;
      chunk[a] = first[a];
    }
    if (a < 0) break;
  }
  return {};
}

}  // namespace fluocast::io
