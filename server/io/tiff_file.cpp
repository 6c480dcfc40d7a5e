#include "io/tiff_file.hpp"

#include <fcntl.h>
#include <tiffio.h>
#include <unistd.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace fluocast::io {

struct TiffFile::State {
  std::string name;
  std::string last_error;
  SharedBytes memory;         // in-memory input (kept alive while open)
  std::uint64_t position = 0;  // read position in memory
};

namespace {

int capture_error(TIFF* /*tif*/, void* user_data, const char* /*module*/, const char* fmt, va_list ap) {
  auto* state = static_cast<TiffFile::State*>(user_data);
  char buffer[512];
  std::vsnprintf(buffer, sizeof buffer, fmt, ap);
  if (state->last_error.empty()) state->last_error = buffer;  // the first error is the cause
  return 1;
}

int ignore_warning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

// Client procedures for an in-memory TIFF; the handle is the State.
tmsize_t memory_read(thandle_t handle, void* buffer, tmsize_t size) {
  auto* state = static_cast<TiffFile::State*>(handle);
  const auto& bytes = *state->memory;
  if (size < 0 || state->position >= bytes.size()) return 0;
  const auto count = std::min<std::uint64_t>(static_cast<std::uint64_t>(size), bytes.size() - state->position);
  std::memcpy(buffer, bytes.data() + state->position, count);
  state->position += count;
  return static_cast<tmsize_t>(count);
}
tmsize_t memory_write(thandle_t, void*, tmsize_t) { return 0; }
toff_t memory_seek(thandle_t handle, toff_t offset, int whence) {
  auto* state = static_cast<TiffFile::State*>(handle);
  const auto size = static_cast<std::uint64_t>(state->memory->size());
  std::uint64_t base = 0;
  if (whence == SEEK_CUR) base = state->position;
  if (whence == SEEK_END) base = size;
  state->position = base + offset;  // reads past the end return 0 bytes
  return state->position;
}
int memory_close(thandle_t) { return 0; }
toff_t memory_size(thandle_t handle) { return static_cast<TiffFile::State*>(handle)->memory->size(); }
int memory_map(thandle_t, void**, toff_t*) { return 0; }
void memory_unmap(thandle_t, void*, toff_t) {}

struct OptionsDeleter { void operator()(TIFFOpenOptions* o) const { TIFFOpenOptionsFree(o); } };

}  // namespace

void TiffFile::Closer::operator()(tiff* t) const { TIFFClose(t); }

TiffFile::TiffFile(std::unique_ptr<State> state, std::unique_ptr<tiff, Closer> tif)
    : state_(std::move(state)), tif_(std::move(tif)) {}
TiffFile::TiffFile(TiffFile&&) noexcept = default;
TiffFile& TiffFile::operator=(TiffFile&&) noexcept = default;
TiffFile::~TiffFile() = default;

const std::string& TiffFile::name() const { return state_->name; }

core::Result<TiffFile> TiffFile::open(const TiffInput& input, std::size_t max_alloc_bytes) {
  auto state = std::make_unique<State>();
  state->name = input.name.empty() ? input.path.filename().string() : input.name;
  std::unique_ptr<TIFFOpenOptions, OptionsDeleter> options(TIFFOpenOptionsAlloc());
  TIFFOpenOptionsSetErrorHandlerExtR(options.get(), capture_error, state.get());
  TIFFOpenOptionsSetWarningHandlerExtR(options.get(), ignore_warning, state.get());
  TIFFOpenOptionsSetMaxSingleMemAlloc(options.get(), static_cast<tmsize_t>(max_alloc_bytes));

  TIFF* raw = nullptr;
  if (input.load) {
    auto bytes = input.load();
    if (!bytes) return bytes.error();
    state->memory = std::move(bytes).value();
    // "m": no memory mapping; "r": read-only.
    raw = TIFFClientOpenExt(state->name.c_str(), "rm", state.get(), memory_read, memory_write, memory_seek,
                            memory_close, memory_size, memory_map, memory_unmap, options.get());
  } else {
    // Open the descriptor ourselves so libtiff only ever sees (and reports) the basename.
    const int fd = ::open(input.path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
      const int e = errno;
      return core::make_error(e == ENOENT ? core::ErrorCode::kNotFound : core::ErrorCode::kIo,
                              state->name + ": cannot open (" + std::strerror(e) + ")");
    }
    // "m": plain read() into our buffers; mapping each file costs a page fault per 4 KiB.
    raw = TIFFFdOpenExt(fd, state->name.c_str(), "rm", options.get());
    if (!raw) ::close(fd);
  }
  if (!raw) {
    std::string message = state->name + ": not a readable TIFF";
    if (!state->last_error.empty()) message += " (" + state->last_error + ")";
    return core::make_error(core::ErrorCode::kCorruptData, message);
  }
  std::unique_ptr<tiff, Closer> tif(raw);
  return TiffFile(std::move(state), std::move(tif));
}

bool TiffFile::big_tiff() const { return TIFFIsBigTIFF(tif_.get()) != 0; }

core::Result<std::vector<std::pair<std::uint64_t, TiffPage>>> TiffFile::pages(int max_directories) {
  std::vector<std::pair<std::uint64_t, TiffPage>> pages;
  if (!TIFFSetDirectory(tif_.get(), 0)) return error(core::ErrorCode::kCorruptData, "cannot read the first page");
  while (true) {
    auto p = page();
    if (!p) return p.error();
    pages.emplace_back(TIFFCurrentDirOffset(tif_.get()), std::move(p).value());
    if (static_cast<int>(pages.size()) > max_directories) {
      return error(core::ErrorCode::kResourceExhausted, "holds more than " + std::to_string(max_directories) + " pages");
    }
    if (TIFFLastDirectory(tif_.get())) break;
    if (!TIFFReadDirectory(tif_.get())) {
      // A broken link after valid pages: keep what was readable only if libtiff saw no error.
      if (!state_->last_error.empty()) {
        return error(core::ErrorCode::kCorruptData, "page " + std::to_string(pages.size()) + " is unreadable");
      }
      break;
    }
  }
  state_->last_error.clear();
  if (!TIFFSetSubDirectory(tif_.get(), pages.front().first)) {
    return error(core::ErrorCode::kCorruptData, "cannot return to the first page");
  }
  return pages;
}

core::Result<std::vector<std::uint64_t>> TiffFile::directory_offsets(int max_directories) {
  auto all = pages(max_directories);
  if (!all) return all.error();
  std::vector<std::uint64_t> offsets;
  offsets.reserve(all->size());
  for (const auto& [offset, p] : all.value()) offsets.push_back(offset);
  return offsets;
}

std::uint64_t TiffFile::current_directory_offset() const { return TIFFCurrentDirOffset(tif_.get()); }

core::Status TiffFile::set_directory_offset(std::uint64_t offset) {
  if (TIFFCurrentDirOffset(tif_.get()) == offset) return {};
  if (!TIFFSetSubDirectory(tif_.get(), offset)) return error(core::ErrorCode::kCorruptData, "cannot read a page");
  return {};
}

core::Status TiffFile::set_directory(int index) {
  if (index < 0 || !TIFFSetDirectory(tif_.get(), static_cast<tdir_t>(index))) {
    return error(core::ErrorCode::kCorruptData, "page " + std::to_string(index) + " is missing or unreadable");
  }
  return {};
}

core::Result<TiffPage> TiffFile::page() {
  TIFF* t = tif_.get();
  TiffPage p;
  if (!TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &p.width) || !TIFFGetField(t, TIFFTAG_IMAGELENGTH, &p.height)) {
    return error(core::ErrorCode::kCorruptData, "a page has no image size");
  }
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &p.samples);
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &p.bits);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &p.sample_format);
  TIFFGetFieldDefaulted(t, TIFFTAG_PLANARCONFIG, &p.planar);
  TIFFGetFieldDefaulted(t, TIFFTAG_COMPRESSION, &p.compression);
  TIFFGetFieldDefaulted(t, TIFFTAG_PHOTOMETRIC, &p.photometric);
  TIFFGetFieldDefaulted(t, TIFFTAG_RESOLUTIONUNIT, &p.resolution_unit);
  std::uint32_t subfile = 0;
  if (TIFFGetField(t, TIFFTAG_SUBFILETYPE, &subfile)) p.subfile_type = subfile;
  p.tiled = TIFFIsTiled(t) != 0;
  char* description = nullptr;
  if (TIFFGetField(t, TIFFTAG_IMAGEDESCRIPTION, &description) && description) p.description = description;
  float resolution = 0.0f;
  if (TIFFGetField(t, TIFFTAG_XRESOLUTION, &resolution)) p.x_resolution = resolution;
  if (TIFFGetField(t, TIFFTAG_YRESOLUTION, &resolution)) p.y_resolution = resolution;
  if (p.width == 0 || p.height == 0 || p.samples == 0) return error(core::ErrorCode::kCorruptData, "a page is empty");
  return p;
}

core::Result<std::vector<std::uint64_t>> TiffFile::sub_ifd_offsets(int max_count) {
  std::uint16_t count = 0;
  std::uint64_t* offsets = nullptr;
  if (!TIFFGetField(tif_.get(), TIFFTAG_SUBIFD, &count, &offsets) || count == 0 || offsets == nullptr) {
    return std::vector<std::uint64_t>{};
  }
  if (count > max_count) {
    return error(core::ErrorCode::kResourceExhausted,
                 "a page lists " + std::to_string(count) + " SubIFDs, more than " + std::to_string(max_count));
  }
  return std::vector<std::uint64_t>(offsets, offsets + count);
}

std::optional<std::span<const std::byte>> TiffFile::tag_bytes(std::uint32_t tag) {
  const TIFFField* field = TIFFFindField(tif_.get(), tag, TIFF_ANY);
  if (!field) return std::nullopt;
  std::uint32_t count = 0;
  void* data = nullptr;
  if (TIFFFieldPassCount(field)) {
    if (TIFFFieldReadCount(field) == TIFF_VARIABLE2) {
      if (!TIFFGetField(tif_.get(), tag, &count, &data)) return std::nullopt;
    } else {
      std::uint16_t count16 = 0;
      if (!TIFFGetField(tif_.get(), tag, &count16, &data)) return std::nullopt;
      count = count16;
    }
  } else {
    return std::nullopt;  // known scalar tags are read through page()
  }
  if (!data) return std::nullopt;
  const auto width = static_cast<std::size_t>(TIFFFieldSetGetSize(field));
  return std::span<const std::byte>(static_cast<const std::byte*>(data), count * std::max<std::size_t>(width, 1));
}

core::Result<core::DataType> TiffPage::data_type() const {
  if (sample_format == SAMPLEFORMAT_IEEEFP && bits == 32) return core::DataType::kF32;
  if (sample_format == SAMPLEFORMAT_UINT || sample_format == SAMPLEFORMAT_VOID) {
    if (bits == 8) return core::DataType::kU8;
    if (bits == 16) return core::DataType::kU16;
  }
  const char* kind = sample_format == SAMPLEFORMAT_INT      ? "signed integer"
                     : sample_format == SAMPLEFORMAT_IEEEFP ? "floating-point"
                                                            : "unsigned integer";
  return core::make_error(core::ErrorCode::kUnsupported, std::to_string(bits) + "-bit " + kind +
                                                             " samples are not supported (8/16-bit unsigned or "
                                                             "32-bit float)");
}

core::Status TiffFile::read_page(const TiffPage& page, std::span<std::byte* const> outputs) {
  TIFF* t = tif_.get();
  auto type = page.data_type();
  if (!type) return error(type.error().code, type.error().message);
  const std::size_t bpv = core::bytes_per_voxel(type.value());
  const std::size_t width = page.width;
  const std::size_t height = page.height;
  const bool separate = page.planar == PLANARCONFIG_SEPARATE && page.samples > 1;
  const std::size_t chunk_samples = separate ? 1 : page.samples;  // samples interleaved in one chunk
  const int planes = separate ? page.samples : 1;
  if (outputs.size() < page.samples) return error(core::ErrorCode::kInternal, "too few sample outputs");

  // Copies `rows` rows of `cols` pixels from a decoded chunk (row pitch `chunk_width` pixels)
  // to (x0, y0) of every requested sample's output.
  std::vector<std::byte> chunk;
  auto scatter = [&](int plane, std::size_t x0, std::size_t y0, std::size_t cols, std::size_t rows,
                     std::size_t chunk_width) {
    for (std::size_t s = 0; s < chunk_samples; ++s) {
      const std::size_t sample = separate ? static_cast<std::size_t>(plane) : s;
      std::byte* out = outputs[sample];
      if (!out) continue;
      for (std::size_t r = 0; r < rows; ++r) {
        const std::byte* src = chunk.data() + (r * chunk_width * chunk_samples + s) * bpv;
        std::byte* dst = out + ((y0 + r) * width + x0) * bpv;
        if (chunk_samples == 1) {
          std::memcpy(dst, src, cols * bpv);
        } else {
          for (std::size_t c = 0; c < cols; ++c) std::memcpy(dst + c * bpv, src + c * chunk_samples * bpv, bpv);
        }
      }
    }
  };

  if (page.tiled) {
    std::uint32_t tile_w = 0, tile_h = 0;
    if (!TIFFGetField(t, TIFFTAG_TILEWIDTH, &tile_w) || !TIFFGetField(t, TIFFTAG_TILELENGTH, &tile_h) || !tile_w ||
        !tile_h) {
      return error(core::ErrorCode::kCorruptData, "tiled page without tile size");
    }
    const tmsize_t tile_bytes = TIFFTileSize(t);
    if (tile_bytes <= 0) return error(core::ErrorCode::kCorruptData, "invalid tile size");
    chunk.resize(static_cast<std::size_t>(tile_bytes));
    for (int plane = 0; plane < planes; ++plane) {
      for (std::size_t y = 0; y < height; y += tile_h) {
        for (std::size_t x = 0; x < width; x += tile_w) {
          const ttile_t tile = TIFFComputeTile(t, static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y), 0,
                                               static_cast<std::uint16_t>(plane));
          if (TIFFReadEncodedTile(t, tile, chunk.data(), tile_bytes) < 0) {
            return error(core::ErrorCode::kCorruptData, "tile " + std::to_string(tile) + " is truncated or corrupt");
          }
          scatter(plane, x, y, std::min<std::size_t>(tile_w, width - x), std::min<std::size_t>(tile_h, height - y),
                  tile_w);
        }
      }
    }
    return {};
  }

  std::uint32_t rows_per_strip = 0;
  TIFFGetFieldDefaulted(t, TIFFTAG_ROWSPERSTRIP, &rows_per_strip);
  rows_per_strip = std::clamp<std::uint32_t>(rows_per_strip, 1, page.height);
  const std::size_t strips_per_plane = (height + rows_per_strip - 1) / rows_per_strip;
  if (static_cast<std::size_t>(TIFFNumberOfStrips(t)) < strips_per_plane * planes) {
    return error(core::ErrorCode::kCorruptData, "page has fewer strips than its size needs");
  }
  const std::size_t strip_bytes = static_cast<std::size_t>(rows_per_strip) * width * chunk_samples * bpv;
  const bool direct = chunk_samples == 1;  // decode straight into the output: no copy
  if (!direct) chunk.resize(strip_bytes);
  for (int plane = 0; plane < planes; ++plane) {
    for (std::size_t i = 0; i < strips_per_plane; ++i) {
      const std::size_t y = i * rows_per_strip;
      const std::size_t rows = std::min<std::size_t>(rows_per_strip, height - y);
      const std::size_t need = rows * width * chunk_samples * bpv;
      std::byte* target = nullptr;
      if (direct) {
        target = outputs[static_cast<std::size_t>(plane)];
        if (!target) continue;
        target += y * width * bpv;
      } else {
        target = chunk.data();
      }
      const auto strip = static_cast<std::uint32_t>(plane * strips_per_plane + i);
      const tmsize_t got = TIFFReadEncodedStrip(t, strip, target, static_cast<tmsize_t>(need));
      if (got < 0 || static_cast<std::size_t>(got) < need) {
        return error(core::ErrorCode::kCorruptData, "strip " + std::to_string(strip) + " is truncated or corrupt");
      }
      if (!direct) scatter(plane, 0, y, width, rows, width);
    }
  }
  return {};
}

core::Error TiffFile::error(core::ErrorCode code, const std::string& what) const {
  std::string message = state_->name + ": " + what;
  if (!state_->last_error.empty()) message += " (" + state_->last_error + ")";
  state_->last_error.clear();
  return core::make_error(code, message);
}

bool has_tiff_signature(std::span<const std::byte> head) {
  if (head.size() < 4) return false;
  const auto b = [&](std::size_t i) { return static_cast<unsigned char>(head[i]); };
  const bool little = b(0) == 'I' && b(1) == 'I';
  const bool big = b(0) == 'M' && b(1) == 'M';
  if (!little && !big) return false;
  const unsigned version = little ? (b(2) | (b(3) << 8)) : ((b(2) << 8) | b(3));
  return version == 42 || version == 43;
}

}  // namespace fluocast::io
