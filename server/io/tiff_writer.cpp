#include "io/tiff_writer.hpp"
#include "io/tiff_plane_writer.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

enum class SampleKind : std::uint16_t { kUnsigned = SAMPLEFORMAT_UINT, kFloat = SAMPLEFORMAT_IEEEFP };

// What one stack looks like on disk; `data` holds dims.x*dims.y*dims.z samples of `bytes` each.
struct StackLayout {
  glm::ivec3 dims{0};
  glm::dvec3 spacing_um{1.0};
  int bytes = 1;
  SampleKind kind = SampleKind::kUnsigned;
  const std::byte* data = nullptr;
  const PlaneReader* planes = nullptr;  // instead of `data`: one z plane at a time
};

struct HandlerState {
  std::string first_error;
};

int capture_error(TIFF*, void* user_data, const char*, const char* fmt, va_list ap) {
  auto* state = static_cast<HandlerState*>(user_data);
  char buffer[512];
  std::vsnprintf(buffer, sizeof buffer, fmt, ap);
  if (state->first_error.empty()) state->first_error = buffer;  // the first error is the cause
  return 1;
}
int ignore_warning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

struct OptionsDeleter { void operator()(TIFFOpenOptions* o) const { TIFFOpenOptionsFree(o); } };
struct TiffCloser { void operator()(TIFF* t) const { TIFFClose(t); } };

// Owns a descriptor; closes it once.
class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() { reset(); }
  int get() const { return fd_; }
  int release() { const int fd = fd_; fd_ = -1; return fd; }
  void reset() { if (fd_ >= 0) ::close(fd_); fd_ = -1; }

 private:
  int fd_;
};

// Removes the temporary file unless the rename committed it.
class TempFileGuard {
 public:
  explicit TempFileGuard(fs::path path) : path_(std::move(path)) {}
  TempFileGuard(const TempFileGuard&) = delete;
  TempFileGuard& operator=(const TempFileGuard&) = delete;
  ~TempFileGuard() { if (!committed_) ::unlink(path_.c_str()); }
  void commit() { committed_ = true; }

 private:
  fs::path path_;
  bool committed_ = false;
};

std::string display_name(const fs::path& path) {
  const std::string name = path.filename().string();
  return name.empty() ? std::string("output") : name;
}

core::Error write_error(const fs::path& target, core::ErrorCode code, const std::string& what) {
  return core::make_error(code, "cannot write " + display_name(target) + ": " + what);
}

core::Status validate(const fs::path& path, const StackLayout& stack, std::size_t sample_count) {
  if (path.empty() || path.filename().empty()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the output path must name a file");
  }
  const glm::ivec3 d = stack.dims;
  if (d.x <= 0 || d.y <= 0 || d.z <= 0) {
    return write_error(path, core::ErrorCode::kInvalidArgument,
                       "dimensions " + std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z) +
                           " are not positive");
  }
  const std::size_t expected = static_cast<std::size_t>(d.x) * static_cast<std::size_t>(d.y) *
                               static_cast<std::size_t>(d.z);
  if (sample_count != expected || (stack.data == nullptr && stack.planes == nullptr)) {
    return write_error(path, core::ErrorCode::kInvalidArgument,
                       "holds " + std::to_string(sample_count) + " voxels but the dimensions need " +
                           std::to_string(expected));
  }
  for (int axis = 0; axis < 3; ++axis) {
    const double s = stack.spacing_um[axis];
    if (!std::isfinite(s) || s <= 0.0) {
      return write_error(path, core::ErrorCode::kInvalidArgument, "the voxel size must be finite and positive");
    }
  }
  return {};
}

std::string imagej_description(const StackLayout& stack) {
  char spacing[64];
  std::snprintf(spacing, sizeof spacing, "%.17g", stack.spacing_um.z);
  std::string text = "ImageJ=1.11a\nimages=" + std::to_string(stack.dims.z) + "\n";
  if (stack.dims.z > 1) text += "slices=" + std::to_string(stack.dims.z) + "\n";
  text += "unit=micron\nspacing=" + std::string(spacing) + "\nloop=false\n";
  return text;
}

// A sibling of `target` that no one else uses: same folder (so rename is atomic), hidden, unique.
fs::path temporary_sibling(const fs::path& target) {
  static std::atomic<unsigned> counter{0};
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  return folder / ("." + target.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                   std::to_string(counter.fetch_add(1)));
}

core::Status fsync_folder(const fs::path& target) {
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  Fd dir(::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir.get() < 0 || ::fsync(dir.get()) != 0) {
    return write_error(target, core::ErrorCode::kIo, std::string("cannot sync the folder (") + std::strerror(errno) + ")");
  }
  return {};
}

// Pages into an open TIFF; failures carry libtiff's first captured message.
core::Status write_pages(TIFF* tif, const StackLayout& stack, const HandlerState& state, const fs::path& target) {
  const auto fail = [&](const std::string& what) {
    std::string message = what;
    if (!state.first_error.empty()) message += " (" + state.first_error + ")";
    return write_error(target, core::ErrorCode::kIo, message);
  };
  const std::size_t row_bytes = static_cast<std::size_t>(stack.dims.x) * static_cast<std::size_t>(stack.bytes);
  // ~256 KiB strips: big enough for Deflate, small enough for readers that decode a strip at a time.
  const auto rows_per_strip = static_cast<std::uint32_t>(
      std::clamp<std::size_t>((std::size_t{256} << 10) / row_bytes, 1, static_cast<std::size_t>(stack.dims.y)));
  const std::string description = imagej_description(stack);
  // Horizontal differencing helps Deflate on integer images; ImageJ reads it for 8/16-bit only.
  const bool predictor = stack.kind == SampleKind::kUnsigned && stack.bytes <= 2;
  // libtiff's predictor rewrites the buffer it is given, so strips go through a scratch copy.
  std::vector<std::byte> strip(row_bytes * rows_per_strip);
  const std::size_t page_bytes = row_bytes * static_cast<std::size_t>(stack.dims.y);
  std::vector<std::byte> plane(stack.planes != nullptr ? page_bytes : 0);

  for (int z = 0; z < stack.dims.z; ++z) {
    TIFFSetField(tif, TIFFTAG_SUBFILETYPE, 0u);
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, static_cast<std::uint32_t>(stack.dims.x));
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, static_cast<std::uint32_t>(stack.dims.y));
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, static_cast<std::uint16_t>(stack.bytes * 8));
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, static_cast<std::uint16_t>(1));
    TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, static_cast<std::uint16_t>(stack.kind));
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, static_cast<std::uint16_t>(PHOTOMETRIC_MINISBLACK));
    TIFFSetField(tif, TIFFTAG_PLANARCONFIG, static_cast<std::uint16_t>(PLANARCONFIG_CONTIG));
    TIFFSetField(tif, TIFFTAG_COMPRESSION, static_cast<std::uint16_t>(COMPRESSION_ADOBE_DEFLATE));
    if (predictor) TIFFSetField(tif, TIFFTAG_PREDICTOR, static_cast<std::uint16_t>(PREDICTOR_HORIZONTAL));
    TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, rows_per_strip);
    // Pixels per micron with unit "none", as ImageJ writes them; the description says "micron".
    TIFFSetField(tif, TIFFTAG_XRESOLUTION, 1.0 / stack.spacing_um.x);
    TIFFSetField(tif, TIFFTAG_YRESOLUTION, 1.0 / stack.spacing_um.y);
    TIFFSetField(tif, TIFFTAG_RESOLUTIONUNIT, static_cast<std::uint16_t>(RESUNIT_NONE));
    TIFFSetField(tif, TIFFTAG_SOFTWARE, "fluocast");
    if (z == 0) TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, description.c_str());

    const std::byte* page = nullptr;
    if (stack.planes != nullptr) {
      if (auto s = (*stack.planes)(z, plane); !s) return s.error();
      page = plane.data();
    } else {
      page = stack.data + page_bytes * static_cast<std::size_t>(z);
    }
    std::uint32_t strip_index = 0;
    for (std::uint32_t row = 0; row < static_cast<std::uint32_t>(stack.dims.y); row += rows_per_strip, ++strip_index) {
      const std::uint32_t rows = std::min(rows_per_strip, static_cast<std::uint32_t>(stack.dims.y) - row);
      const std::size_t size = row_bytes * rows;
      std::memcpy(strip.data(), page + row_bytes * row, size);
      if (TIFFWriteEncodedStrip(tif, strip_index, strip.data(), static_cast<tmsize_t>(size)) < 0) {
        return fail("writing slice " + std::to_string(z) + " failed");
      }
    }
    if (!TIFFWriteDirectory(tif)) return fail("writing slice " + std::to_string(z) + " failed");
  }
  return {};
}

core::Status write_stack(const fs::path& target, const StackLayout& stack) {
  std::error_code ec;
  if (fs::is_directory(target, ec)) {
    return write_error(target, core::ErrorCode::kInvalidArgument, "a folder of that name exists");
  }
  const fs::path temp = temporary_sibling(target);
  Fd fd(::open(temp.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0644));
  if (fd.get() < 0) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) return write_error(target, core::ErrorCode::kNotFound, "its folder does not exist");
    return write_error(target, e == EACCES || e == EROFS ? core::ErrorCode::kPermissionDenied : core::ErrorCode::kIo,
                       std::string("cannot create it (") + std::strerror(e) + ")");
  }
  TempFileGuard guard(temp);
  // A second descriptor survives TIFFClose (which closes the first) so the data can be fsynced.
  Fd sync_fd(::dup(fd.get()));
  if (sync_fd.get() < 0) return write_error(target, core::ErrorCode::kIo, std::strerror(errno));

  HandlerState state;
  std::unique_ptr<TIFFOpenOptions, OptionsDeleter> options(TIFFOpenOptionsAlloc());
  TIFFOpenOptionsSetErrorHandlerExtR(options.get(), capture_error, &state);
  TIFFOpenOptionsSetWarningHandlerExtR(options.get(), ignore_warning, &state);
  // Classic TIFF (what ImageJ reads) unless the samples alone approach its 4 GiB offset limit.
  const std::uint64_t raw_bytes = static_cast<std::uint64_t>(stack.dims.x) * static_cast<std::uint64_t>(stack.dims.y) *
                                  static_cast<std::uint64_t>(stack.dims.z) * static_cast<std::uint64_t>(stack.bytes);
  const char* mode = raw_bytes > (std::uint64_t{3} << 30) ? "w8" : "w";
  const std::string name = display_name(target);
  TIFF* raw = TIFFFdOpenExt(fd.get(), name.c_str(), mode, options.get());
  if (raw == nullptr) {
    return write_error(target, core::ErrorCode::kIo, "libtiff cannot start the file" +
                                                         (state.first_error.empty() ? "" : " (" + state.first_error + ")"));
  }
  fd.release();  // libtiff closes it now
  {
    std::unique_ptr<TIFF, TiffCloser> tif(raw);
    if (auto s = write_pages(tif.get(), stack, state, target); !s) return s.error();
    if (!TIFFFlush(tif.get())) {
      return write_error(target, core::ErrorCode::kIo,
                         "flushing failed" + (state.first_error.empty() ? "" : " (" + state.first_error + ")"));
    }
  }
  if (::fsync(sync_fd.get()) != 0) {
    return write_error(target, core::ErrorCode::kIo, std::string("cannot sync (") + std::strerror(errno) + ")");
  }
  sync_fd.reset();
  if (::rename(temp.c_str(), target.c_str()) != 0) {
    return write_error(target, core::ErrorCode::kIo, std::string("cannot replace it (") + std::strerror(errno) + ")");
  }
  guard.commit();
  return fsync_folder(target);
}

}  // namespace

core::Status write_tiff(const fs::path& path, const core::Volume& volume) {
  StackLayout stack;
  stack.dims = volume.dims();
  stack.spacing_um = volume.spacing_um();
  stack.bytes = static_cast<int>(core::bytes_per_voxel(volume.type()));
  stack.kind = volume.type() == core::DataType::kF32 ? SampleKind::kFloat : SampleKind::kUnsigned;
  stack.data = volume.bytes().data();
  const std::size_t samples = stack.bytes > 0 ? volume.byte_size() / static_cast<std::size_t>(stack.bytes) : 0;
  if (auto s = validate(path, stack, samples); !s) return s.error();
  return write_stack(path, stack);
}

core::Status write_tiff_planes(const fs::path& path, glm::ivec3 dims, glm::dvec3 spacing_um, core::DataType type,
                               const PlaneReader& read_plane) {
  StackLayout stack;
  stack.dims = dims;
  stack.spacing_um = spacing_um;
  stack.bytes = static_cast<int>(core::bytes_per_voxel(type));
  stack.kind = type == core::DataType::kF32 ? SampleKind::kFloat : SampleKind::kUnsigned;
  stack.planes = &read_plane;
  if (!read_plane) return core::make_error(core::ErrorCode::kInvalidArgument, "no plane reader");
  const std::size_t samples = static_cast<std::size_t>(std::max(dims.x, 0)) * static_cast<std::size_t>(std::max(dims.y, 0)) *
                              static_cast<std::size_t>(std::max(dims.z, 0));
  if (auto s = validate(path, stack, samples); !s) return s.error();
  return write_stack(path, stack);
}

core::Status write_tiff_labels(const fs::path& path, glm::ivec3 dims, glm::dvec3 spacing_um,
                               std::span<const std::uint32_t> labels) {
  StackLayout stack;
  stack.dims = dims;
  stack.spacing_um = spacing_um;
  stack.bytes = 4;
  stack.kind = SampleKind::kUnsigned;
  stack.data = reinterpret_cast<const std::byte*>(labels.data());
  if (auto s = validate(path, stack, labels.size()); !s) return s.error();
  return write_stack(path, stack);
}

}  // namespace fluocast::io
