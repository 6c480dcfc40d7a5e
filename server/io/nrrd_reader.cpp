// NRRD (teem's "nearly raw raster data"): a text header then raw or gzip-compressed samples,
// attached or in a detached data file beside the header. Axis roles come from `kinds`:
// a leading non-spatial axis holds interleaved channels, a trailing `time` axis timepoints and
// any other trailing non-spatial axis planar channels. Raw timepoints larger than
// OpenOptions::stream_above_bytes are streamed (issue #9 p3): boxes are read with pread at
// computed offsets, never the whole timepoint. Gzip cannot be read in parts: such a file over
// the bound is inflated once into a raw cache file in OpenOptions::inflate_cache_dir (atomically,
// after a disk-space check and within the folder's cap, io/inflate_cache.hpp), reused while the
// source's size and modification time match, held open while the dataset is, and streamed from
// there; without a cache folder it is refused.
#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <limits>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string_view>

#include "io/atomic_file.hpp"
#include "io/buffer_pool.hpp"
#include "io/free_space.hpp"
#include "io/inflate_cache.hpp"
#include "io/nrrd_header.hpp"
#include "io/read_progress.hpp"
#include "io/reader.hpp"
#include "io/source_survey.hpp"
#include "io/text_utils.hpp"

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

core::Error nrrd_error(const std::string& name, core::ErrorCode code, const std::string& what) {
  return core::make_error(code, name + ": " + what);
}

constexpr std::uint64_t kReadPiece = std::uint64_t{4} << 20;

struct GzipCloser { void operator()(z_stream* z) const { inflateEnd(z); delete z; } };

// A gzip stream read from a file offset on: fills output pieces, refilling its input as needed.
class GzipInflater {
 public:
  static core::Result<GzipInflater> open(std::ifstream& in, std::uint64_t at) {
    in.seekg(static_cast<std::streamoff>(at));
    std::unique_ptr<z_stream, GzipCloser> z(new z_stream{});
    if (inflateInit2(z.get(), 16 + MAX_WBITS) != Z_OK) {
      delete z.release();
      return core::make_error(core::ErrorCode::kInternal, "cannot start gzip decoding");
    }
    return GzipInflater(in, std::move(z));
  }

  // Fills `room` bytes at `out`; fewer only where the stream ends (then an error: the header
  // declared more).
  core::Status fill(unsigned char* out, std::uint64_t room) {
    z_->next_out = out;
    z_->avail_out = static_cast<uInt>(room);
    int rc = Z_OK;
    while (z_->avail_out > 0 && rc != Z_STREAM_END) {
      if (z_->avail_in == 0) {
        in_->read(reinterpret_cast<char*>(input_.data()), static_cast<std::streamsize>(input_.size()));
        const auto got = in_->gcount();
        if (got <= 0) return core::make_error(core::ErrorCode::kCorruptData, "the gzip data is truncated");
        z_->next_in = input_.data();
        z_->avail_in = static_cast<uInt>(got);
      }
      rc = inflate(z_.get(), Z_NO_FLUSH);
      if (rc != Z_OK && rc != Z_STREAM_END && rc != Z_BUF_ERROR) {
        return core::make_error(core::ErrorCode::kCorruptData, "the gzip data is corrupt");
      }
    }
    if (z_->avail_out > 0) return core::make_error(core::ErrorCode::kCorruptData, "the gzip data ends before the declared size");
    return {};
  }

 private:
  GzipInflater(std::ifstream& in, std::unique_ptr<z_stream, GzipCloser> z)
      : in_(&in), z_(std::move(z)), input_(1 << 16) {}

  std::ifstream* in_;
  std::unique_ptr<z_stream, GzipCloser> z_;
  std::vector<unsigned char> input_;
};

// Reads `size` bytes at uncompressed offset `skip` of a gzip stream starting at file offset `at`.
core::Status read_gzip(std::ifstream& in, std::uint64_t at, std::uint64_t skip, std::byte* out, std::uint64_t size,
                       ReadProgress* progress = nullptr) {
  auto gzip = GzipInflater::open(in, at);
  if (!gzip) return gzip.error();
  std::vector<unsigned char> discard(1 << 16);
  for (std::uint64_t skipped = 0; skipped < skip;) {
    const std::uint64_t room = std::min<std::uint64_t>(discard.size(), skip - skipped);
    if (auto s = gzip->fill(discard.data(), room); !s) return s;
    skipped += room;
  }
  // Pieces of kReadPiece so that progress and cancellation are seen while inflating.
  for (std::uint64_t produced = 0; produced < size;) {
    const std::uint64_t room = std::min<std::uint64_t>(size - produced, kReadPiece);
    if (auto s = gzip->fill(reinterpret_cast<unsigned char*>(out) + produced, room); !s) return s;
    produced += room;
    if (auto s = advance_bytes(progress, room); !s) return s;
  }
  return {};
}

// Inflates the whole gzip stream starting at file offset `at` (exactly `size` bytes) into `out`,
// in pieces, counting them on `progress`.
core::Status inflate_gzip_to(std::ifstream& in, std::uint64_t at, std::uint64_t size, AtomicFileWriter& out,
                             ReadProgress* progress) {
  auto gzip = GzipInflater::open(in, at);
  if (!gzip) return gzip.error();
  const auto piece_bytes = static_cast<std::size_t>(std::min<std::uint64_t>(size, kReadPiece));
  auto piece = std::make_unique_for_overwrite<unsigned char[]>(piece_bytes);
  for (std::uint64_t produced = 0; produced < size;) {
    const auto room = static_cast<std::size_t>(std::min<std::uint64_t>(piece_bytes, size - produced));
    if (auto s = gzip->fill(piece.get(), room); !s) return s;
    if (auto s = out.write(std::as_bytes(std::span(piece.get(), room))); !s) {
      return core::make_error(core::ErrorCode::kIo, "the inflated copy cannot be written (is the disk full?)");
    }
    produced += room;
    if (auto s = advance_bytes(progress, room); !s) return s;
  }
  return {};
}

// FNV-1a: a stable name for a source's cache file across runs (std::hash need not be).
std::uint64_t stable_hash(std::string_view text) {
  std::uint64_t h = 14695981039346656037ull;
  for (const char c : text) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  return h;
}

// An open file descriptor, closed with its last owner (reads use pread: no shared offset).
class SharedFile {
 public:
  explicit SharedFile(int fd) : fd_(fd) {}
  ~SharedFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  SharedFile(const SharedFile&) = delete;
  SharedFile& operator=(const SharedFile&) = delete;
  // Reads exactly `size` bytes at `offset`; false at the end of the file or on an error.
  bool read_exact(std::byte* out, std::size_t size, std::uint64_t offset) const {
    while (size > 0) {
      const ssize_t got = ::pread(fd_, out, size, static_cast<off_t>(offset));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) return false;
      out += got;
      size -= static_cast<std::size_t>(got);
      offset += static_cast<std::uint64_t>(got);
    }
    return true;
  }

 private:
  int fd_;
};

// One channel of one raw timepoint: voxel v of channel c lies at `base` + (interleaved:
// (v * C + c) * bpv, planar: (c * voxels + v) * bpv). Boxes are read z by z: one pread per z when
// the rows' span is at most kMaxOverRead times the box's bytes, else one per row.
class NrrdChannelSource final : public core::VoxelSource {
 public:
  NrrdChannelSource(std::string name, std::shared_ptr<const SharedFile> file, glm::ivec3 dims, core::DataType type,
                    int channels, int channel, bool interleaved, bool big_endian, std::uint64_t base)
      : name_(std::move(name)), file_(std::move(file)), dims_(dims), type_(type),
        bpv_(core::bytes_per_voxel(type)), stride_(interleaved ? bpv_ * static_cast<std::size_t>(channels) : bpv_),
        big_endian_(big_endian) {
    const std::uint64_t voxels = static_cast<std::uint64_t>(dims.x) * static_cast<std::uint64_t>(dims.y) *
                                 static_cast<std::uint64_t>(dims.z);
    base_ = base + (interleaved ? static_cast<std::uint64_t>(channel) * bpv_
                                : static_cast<std::uint64_t>(channel) * voxels * bpv_);
  }

  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    static constexpr std::uint64_t kMaxOverRead = 8;
    const auto dx = static_cast<std::uint64_t>(dims_.x), dy = static_cast<std::uint64_t>(dims_.y);
    const auto sx = static_cast<std::uint64_t>(size.x);
    // Voxel records (stride_ bytes; the channel's sample first) from the first row's start to
    // the last row's end of one z.
    const std::uint64_t span = (static_cast<std::uint64_t>(size.y) - 1) * dx + sx;
    const bool one_read = span * stride_ <= kMaxOverRead * sx * static_cast<std::uint64_t>(size.y) * bpv_;
    std::vector<std::byte> scratch((one_read ? span : sx) * stride_);
    std::byte* dst = out.data();
    const auto copy_row = [&](const std::byte* records) {
      if (stride_ == bpv_) {
        std::memcpy(dst, records, sx * bpv_);
      } else {
        for (std::uint64_t i = 0; i < sx; ++i) std::memcpy(dst + i * bpv_, records + i * stride_, bpv_);
      }
      dst += sx * bpv_;
    };
    for (int z = origin.z; z < origin.z + size.z; ++z) {
      const std::uint64_t first = (static_cast<std::uint64_t>(z) * dy + static_cast<std::uint64_t>(origin.y)) * dx +
                                  static_cast<std::uint64_t>(origin.x);
      if (one_read) {
        // The last record needs only its sample, not the whole record.
        const std::size_t bytes = static_cast<std::size_t>((span - 1) * stride_ + bpv_);
        if (!file_->read_exact(scratch.data(), bytes, base_ + first * stride_)) return truncated();
        for (int y = 0; y < size.y; ++y) copy_row(scratch.data() + static_cast<std::size_t>(y) * dx * stride_);
      } else {
        for (int y = 0; y < size.y; ++y) {
          const std::size_t bytes = static_cast<std::size_t>((sx - 1) * stride_ + bpv_);
          if (!file_->read_exact(scratch.data(), bytes, base_ + (first + static_cast<std::uint64_t>(y) * dx) * stride_)) {
            return truncated();
          }
          copy_row(scratch.data());
        }
      }
    }
    if (big_endian_ && bpv_ > 1) {
      for (std::byte* v = out.data(); v < dst; v += bpv_) std::reverse(v, v + bpv_);
    }
    return {};
  }

 private:
  core::Status truncated() const {
    return nrrd_error(name_, core::ErrorCode::kCorruptData, "the data is truncated (a box ends past the end of the file)");
  }

  std::string name_;
  std::shared_ptr<const SharedFile> file_;
  glm::ivec3 dims_;
  core::DataType type_;
  std::size_t bpv_;
  std::size_t stride_;
  bool big_endian_;
  std::uint64_t base_ = 0;
};

class NrrdSource final : public ProgressiveSource {
 public:
  NrrdSource(core::DatasetInfo info, NrrdHeader header, fs::path data_path, std::uint64_t data_offset,
             std::size_t max_bytes, std::shared_ptr<BufferPool> buffers, bool streamed, std::size_t levels_bytes,
             fs::path inflate_dir, std::uint64_t inflate_cap_bytes)
      : info_(std::move(info)), header_(std::move(header)), data_path_(std::move(data_path)),
        data_offset_(data_offset), max_bytes_(max_bytes), buffers_(std::move(buffers)), streamed_(streamed),
        levels_bytes_(levels_bytes), inflate_dir_(std::move(inflate_dir)), inflate_cap_bytes_(inflate_cap_bytes) {}

  core::Result<std::shared_ptr<const core::Timepoint>> read_reporting(int t, ReadProgress* progress) override {
    if (t < 0 || t >= info_.timepoint_count) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "timepoint " + std::to_string(t) + " does not exist");
    }
    if (streamed_) return read_streamed(t, progress);
    auto bytes = core::checked_volume_bytes(glm::i64vec3(info_.dims), info_.channel_count, info_.type, max_bytes_);
    if (!bytes) return bytes.error();
    const std::uint64_t tp_bytes = bytes.value();
    expect_bytes(progress, tp_bytes);
    std::vector<std::byte> raw(tp_bytes);
    std::ifstream in(data_path_, std::ios::binary);
    if (!in) return nrrd_error(info_.name, core::ErrorCode::kIo, "the data file cannot be opened");
    if (header_.gzip) {
      auto status = read_gzip(in, data_offset_, tp_bytes * static_cast<std::uint64_t>(t), raw.data(), tp_bytes, progress);
      if (!status && status.error().code == core::ErrorCode::kCancelled) return status.error();
      if (!status) return nrrd_error(info_.name, status.error().code, status.error().message);
    } else {
      in.seekg(static_cast<std::streamoff>(data_offset_ + tp_bytes * static_cast<std::uint64_t>(t)));
      // Pieces of kReadPiece so that progress and cancellation are seen during a long read.
      for (std::uint64_t at = 0; at < tp_bytes;) {
        const std::uint64_t piece = std::min(kReadPiece, tp_bytes - at);
        in.read(reinterpret_cast<char*>(raw.data() + at), static_cast<std::streamsize>(piece));
        if (static_cast<std::uint64_t>(in.gcount()) != piece) {
          return nrrd_error(info_.name, core::ErrorCode::kCorruptData, "the data is truncated");
        }
        at += piece;
        if (auto s = advance_bytes(progress, piece); !s) return s.error();
      }
    }
    const std::size_t bpv = core::bytes_per_voxel(info_.type);
    if (header_.big_endian && bpv > 1) {
      for (std::size_t i = 0; i < raw.size(); i += bpv) std::reverse(raw.begin() + i, raw.begin() + i + bpv);
    }
    const int channels = info_.channel_count;
    const std::size_t voxels = static_cast<std::size_t>(info_.dims.x) * info_.dims.y * info_.dims.z;
    auto timepoint = std::make_shared<core::Timepoint>();
    timepoint->index = t;
    for (int c = 0; c < channels; ++c) {
      auto volume = make_volume(buffers_, info_.dims, info_.type, info_.voxel_size_um);  // fully written below
      std::byte* dst = volume->bytes().data();
      if (header_.channels_interleaved && channels > 1) {
        for (std::size_t v = 0; v < voxels; ++v) {
          std::memcpy(dst + v * bpv, raw.data() + (v * channels + c) * bpv, bpv);
        }
      } else {
        std::memcpy(dst, raw.data() + voxels * bpv * c, voxels * bpv);
      }
      volume->compute_range();
      timepoint->channels.push_back(std::move(volume));
    }
    return std::shared_ptr<const core::Timepoint>(std::move(timepoint));
  }

 private:
  // Streamed channels reading boxes at their offsets. The open pass (io::survey_source) reads
  // each channel once in slabs of whole planes (about kRangeSlabBytes) for its range, its range
  // grid (first frames skip empty bricks) and its coarse pyramid levels.
  core::Result<std::shared_ptr<const core::Timepoint>> read_streamed(int t, ReadProgress* progress) {
    static constexpr std::size_t kRangeSlabBytes = std::size_t{8} << 20;
    std::uint64_t raw_offset = data_offset_;
    const std::uint64_t voxels = static_cast<std::uint64_t>(info_.dims.x) * static_cast<std::uint64_t>(info_.dims.y) *
                                 static_cast<std::uint64_t>(info_.dims.z);
    const std::uint64_t tp_bytes = voxels * core::bytes_per_voxel(info_.type) * static_cast<std::uint64_t>(info_.channel_count);
    std::shared_ptr<const SharedFile> file;
    if (header_.gzip) {
      auto inflated = inflated_copy(progress, tp_bytes);  // counts the open pass's bytes too
      if (!inflated) return inflated.error();
      file = std::move(*inflated);
      raw_offset = 0;
    } else {
      const int fd = ::open(data_path_.c_str(), O_RDONLY | O_CLOEXEC);
      if (fd < 0) return nrrd_error(info_.name, core::ErrorCode::kIo, "the data file cannot be opened");
      file = std::make_shared<const SharedFile>(fd);
    }
    const std::size_t bpv = core::bytes_per_voxel(info_.type);
    if (!header_.gzip) expect_bytes(progress, tp_bytes);
    const std::size_t plane_bytes = static_cast<std::size_t>(info_.dims.x) * static_cast<std::size_t>(info_.dims.y) * bpv;
    const int slab = static_cast<int>(std::clamp<std::size_t>(kRangeSlabBytes / plane_bytes, 1, static_cast<std::size_t>(info_.dims.z)));
    SurveyLevels levels;
    levels.spacing_um = info_.voxel_size_um;
    levels.channels = info_.channel_count;
    levels.kept_bytes = levels_bytes_;
    auto timepoint = std::make_shared<core::Timepoint>();
    timepoint->index = t;
    std::vector<SourceSurvey> surveys;
    for (int c = 0; c < info_.channel_count; ++c) {
      auto source = std::make_shared<NrrdChannelSource>(info_.name, file, info_.dims, info_.type, info_.channel_count, c,
                                                        header_.channels_interleaved && info_.channel_count > 1,
                                                        header_.big_endian, raw_offset + tp_bytes * static_cast<std::uint64_t>(t));
      // Whole rows are the cheap read (one pread per plane or per row).
      auto survey = survey_source(std::move(source), info_.dims, info_.type, {info_.dims.x, info_.dims.y, slab},
                                  {info_.dims.x, info_.dims.y, 1}, progress, levels);
      if (!survey) return survey.error();
      timepoint->channels.push_back(surveyed_volume(survey.value(), info_.dims, info_.type, info_.voxel_size_um));
      surveys.push_back(std::move(survey.value()));
    }
    attach_survey_levels(*timepoint, surveys);
    return std::shared_ptr<const core::Timepoint>(std::move(timepoint));
  }

  // The raw cache file of a gzip source (all timepoints, inflated once): `<hash of the data
  // file's path>-<its size>-<its mtime>.raw`. A file of that name and the inflated size is reused;
  // older copies of the same source (another size or time) are removed first, then unheld copies
  // of other files while the folder is over its cap. The copy is opened once and held while this
  // source lives, so the cap never removes it from under an open dataset.
  // `also_expected`: the bytes the caller reads next, declared on `progress` with the inflation's.
  core::Result<std::shared_ptr<const SharedFile>> inflated_copy(ReadProgress* progress, std::uint64_t also_expected) {
    std::lock_guard lock(inflate_mutex_);
    if (inflated_) {
      expect_bytes(progress, also_expected);
      return inflated_;
    }
    std::error_code ec;
    const fs::path source = fs::weakly_canonical(data_path_, ec);
    const std::uint64_t source_size = fs::file_size(data_path_, ec);
    const auto mtime = fs::last_write_time(data_path_, ec);
    if (ec) return nrrd_error(info_.name, core::ErrorCode::kIo, "the data file cannot be read");
    char prefix[24];
    std::snprintf(prefix, sizeof prefix, "%016llx-", static_cast<unsigned long long>(stable_hash(source.string())));
    const std::string name = prefix + std::to_string(source_size) + "-" +
                             std::to_string(mtime.time_since_epoch().count()) + ".raw";
    const fs::path cached = inflate_dir_ / name;
    const std::uint64_t total = info_.bytes_per_timepoint() * static_cast<std::uint64_t>(info_.timepoint_count);
    if (fs::is_regular_file(cached, ec) && fs::file_size(cached, ec) == total && !ec) {
      if (auto held = hold(cached)) {
        expect_bytes(progress, also_expected);
        return held;
      }  // removed meanwhile: inflated again below
    }
    fs::create_directories(inflate_dir_, ec);
    fs::permissions(inflate_dir_, fs::perms::owner_all, fs::perm_options::replace, ec);
    for (fs::directory_iterator it(inflate_dir_, ec), end; !ec && it != end; it.increment(ec)) {
      if (it->path().filename().string().starts_with(prefix)) {
        std::error_code ignored;
        fs::remove(it->path(), ignored);  // a copy of an older version of this file
      }
    }
    const std::string what = "the inflated copy of " + info_.name;
    if (auto room = make_room_for_copy(inflate_dir_, total, inflate_cap_bytes_, what); !room) return room.error();
    if (auto s = require_free_space(inflate_dir_, total, what); !s) return s.error();
    auto out = AtomicFileWriter::create(cached);
    if (!out) return nrrd_error(info_.name, out.error().code, "the inflated copy cannot be created");
    std::ifstream in(data_path_, std::ios::binary);
    if (!in) return nrrd_error(info_.name, core::ErrorCode::kIo, "the data file cannot be opened");
    expect_bytes(progress, total + also_expected);
    if (auto s = inflate_gzip_to(in, data_offset_, total, *out, progress); !s) {
      if (s.error().code == core::ErrorCode::kCancelled) return s.error();
      return nrrd_error(info_.name, s.error().code, s.error().message);
    }
    if (auto s = out->commit(); !s) {
      return nrrd_error(info_.name, core::ErrorCode::kIo, "the inflated copy cannot be finished");
    }
    auto held = hold(cached);
    if (!held) return nrrd_error(info_.name, held.error().code, held.error().message);
    return held;
  }

  core::Result<std::shared_ptr<const SharedFile>> hold(const fs::path& copy) {
    auto fd = open_held_copy(copy);
    if (!fd) return fd.error();
    inflated_ = std::make_shared<const SharedFile>(*fd);
    return inflated_;
  }

  core::DatasetInfo info_;
  NrrdHeader header_;
  fs::path data_path_;
  std::uint64_t data_offset_;
  std::size_t max_bytes_;
  std::shared_ptr<BufferPool> buffers_;
  bool streamed_;
  std::size_t levels_bytes_;  // the open pass's pyramid levels, all channels (0 = none)
  fs::path inflate_dir_;      // where a streamed gzip source is inflated
  std::uint64_t inflate_cap_bytes_;  // all copies in inflate_dir_ together (0 = no cap)
  std::mutex inflate_mutex_;  // one inflation per source at a time
  std::shared_ptr<const SharedFile> inflated_;  // the held copy, once made or found
};

}  // namespace

core::Result<ReaderOutput> read_nrrd(const fs::path& path, const OpenOptions& options) {
  const std::string name = path.filename().string();
  std::ifstream in(path, std::ios::binary);
  if (!in) return nrrd_error(name, core::ErrorCode::kNotFound, "cannot be opened");
  std::string head(kMaxNrrdHeaderBytes, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  auto parsed = parse_nrrd_header(head);
  if (!parsed) return nrrd_error(name, parsed.error().code, parsed.error().message);
  NrrdHeader header = std::move(parsed).value();
  constexpr long long kMaxAxis = 1 << 30;  // dims are ints downstream
  if (header.size_x > kMaxAxis || header.size_y > kMaxAxis || header.size_z > kMaxAxis) {
    return nrrd_error(name, core::ErrorCode::kResourceExhausted, "declared dimensions are absurdly large");
  }
  // A timepoint over the streaming bound is never allocated whole: no allocation limit for it.
  const double timepoint_bytes = static_cast<double>(header.size_x) * static_cast<double>(header.size_y) *
                                 static_cast<double>(header.size_z) * static_cast<double>(header.channels) *
                                 static_cast<double>(core::bytes_per_voxel(header.type));
  const bool streamed = options.stream_above_bytes > 0 && timepoint_bytes > static_cast<double>(options.stream_above_bytes);
  if (streamed && header.gzip && options.inflate_cache_dir.empty()) {
    const auto mib = [](double bytes) { return std::to_string(static_cast<long long>(std::ceil(bytes / 1048576.0))); };
    return nrrd_error(name, core::ErrorCode::kResourceExhausted,
                      "a timepoint (" + mib(timepoint_bytes) + " MiB) is larger than the host memory budget (" +
                          mib(static_cast<double>(options.stream_above_bytes)) +
                          " MiB), and gzip-compressed NRRD cannot be read in parts; raise --cache-mb above the "
                          "timepoint's size, start the server with --state-dir (it inflates the file there once and "
                          "streams it), or convert the file to raw NRRD or OME-Zarr to stream it");
  }
  auto counts = core::checked_volume_bytes({header.size_x, header.size_y, header.size_z}, header.channels, header.type,
                                           streamed ? std::numeric_limits<std::size_t>::max() : options.max_volume_bytes);
  if (!counts) return nrrd_error(name, counts.error().code, counts.error().message);
  if (header.channels > options.max_channels || header.timepoints > options.max_timepoints) {
    return nrrd_error(name, core::ErrorCode::kResourceExhausted, "declared channels or timepoints exceed the limits");
  }
  fs::path data_path = path;
  std::uint64_t data_offset = header.header_bytes;
  if (!header.data_file.empty()) {
    const fs::path detached(header.data_file);
    if (detached.has_parent_path() || header.data_file == "." || header.data_file == "..") {
      return nrrd_error(name, core::ErrorCode::kPermissionDenied, "the detached data file must sit beside the header");
    }
    data_path = path.parent_path() / detached;
    data_offset = 0;
  }
  std::error_code ec;
  const std::uint64_t file_size = fs::file_size(data_path, ec);
  if (ec) return nrrd_error(name, core::ErrorCode::kNotFound, "the data file " + header.data_file + " is missing");
  const std::uint64_t total = counts.value() * static_cast<std::uint64_t>(header.timepoints);
  if (header.byte_skip < 0) {
    if (header.gzip) return nrrd_error(name, core::ErrorCode::kCorruptData, "byte skip -1 needs raw encoding");
    if (file_size < total) return nrrd_error(name, core::ErrorCode::kCorruptData, "the data is truncated");
    data_offset = file_size - total;
  } else {
    data_offset += static_cast<std::uint64_t>(header.byte_skip);
  }
  if (!header.gzip && (data_offset > file_size || file_size - data_offset < total)) {
    return nrrd_error(name, core::ErrorCode::kCorruptData,
                      "the data is truncated (" + std::to_string(file_size - std::min(file_size, data_offset)) +
                          " of " + std::to_string(total) + " bytes)");
  }
  core::DatasetInfo info;
  info.name = name;
  info.format = "nrrd";
  info.dims = {static_cast<int>(header.size_x), static_cast<int>(header.size_y), static_cast<int>(header.size_z)};
  info.channel_count = static_cast<int>(header.channels);
  info.timepoint_count = static_cast<int>(header.timepoints);
  info.type = header.type;
  set_voxel_size(info, header.spacing_um[0], header.spacing_um[1], header.spacing_um[2]);
  finish_channels(info);
  ReaderOutput out;
  out.source = std::make_unique<NrrdSource>(info, header, data_path, data_offset, options.max_volume_bytes,
                                            options.buffers, streamed,
                                            survey_levels_bytes(options.streamed_levels_bytes, options.stream_above_bytes),
                                            options.inflate_cache_dir, options.inflate_cache_max_bytes);
  out.info = std::move(info);
  return out;
}

}  // namespace fluocast::io
