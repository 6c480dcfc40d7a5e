// NRRD (teem's "nearly raw raster data"): a text header then raw or gzip-compressed samples,
// attached or in a detached data file beside the header. Axis roles come from `kinds`:
// a leading non-spatial axis holds interleaved channels, a trailing `time` axis timepoints and
// any other trailing non-spatial axis planar channels.
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "io/buffer_pool.hpp"
#include "io/nrrd_header.hpp"
#include "io/read_progress.hpp"
#include "io/reader.hpp"
#include "io/text_utils.hpp"

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

core::Error nrrd_error(const std::string& name, core::ErrorCode code, const std::string& what) {
  return core::make_error(code, name + ": " + what);
}

constexpr std::uint64_t kReadPiece = std::uint64_t{4} << 20;

struct GzipCloser { void operator()(z_stream* z) const { inflateEnd(z); delete z; } };

// Reads `size` bytes at uncompressed offset `skip` of a gzip stream starting at file offset `at`.
core::Status read_gzip(std::ifstream& in, std::uint64_t at, std::uint64_t skip, std::byte* out, std::uint64_t size,
                       ReadProgress* progress = nullptr) {
  in.seekg(static_cast<std::streamoff>(at));
  std::unique_ptr<z_stream, GzipCloser> z(new z_stream{});
  if (inflateInit2(z.get(), 16 + MAX_WBITS) != Z_OK) {
    delete z.release();
    return core::make_error(core::ErrorCode::kInternal, "cannot start gzip decoding");
  }
  std::vector<unsigned char> input(1 << 16);
  std::vector<unsigned char> discard(1 << 16);
  std::uint64_t produced = 0;
  const std::uint64_t want = skip + size;
  int rc = Z_OK;
  while (produced < want) {
    if (z->avail_in == 0) {
      in.read(reinterpret_cast<char*>(input.data()), static_cast<std::streamsize>(input.size()));
      const auto got = in.gcount();
      if (got <= 0) return core::make_error(core::ErrorCode::kCorruptData, "the gzip data is truncated");
      z->next_in = input.data();
      z->avail_in = static_cast<uInt>(got);
    }
    unsigned char* dst;
    std::uint64_t room;
    if (produced < skip) {
      dst = discard.data();
      room = std::min<std::uint64_t>(discard.size(), skip - produced);
    } else {
      dst = reinterpret_cast<unsigned char*>(out) + (produced - skip);
      // Pieces of kReadPiece so that progress and cancellation are seen while inflating.
      room = std::min<std::uint64_t>(want - produced, kReadPiece);
    }
    z->next_out = dst;
    z->avail_out = static_cast<uInt>(room);
    rc = inflate(z.get(), Z_NO_FLUSH);
    const std::uint64_t before = produced;
    produced += room - z->avail_out;
    if (produced > skip) {
      if (auto s = advance_bytes(progress, produced - std::max(before, skip)); !s) return s;
    }
    if (rc == Z_STREAM_END && produced < want) {
      return core::make_error(core::ErrorCode::kCorruptData, "the gzip data ends before the declared size");
    }
    if (rc != Z_OK && rc != Z_STREAM_END && rc != Z_BUF_ERROR) {
      return core::make_error(core::ErrorCode::kCorruptData, "the gzip data is corrupt");
    }
  }
  return {};
}

class NrrdSource final : public ProgressiveSource {
 public:
  NrrdSource(core::DatasetInfo info, NrrdHeader header, fs::path data_path, std::uint64_t data_offset,
             std::size_t max_bytes, std::shared_ptr<BufferPool> buffers)
      : info_(std::move(info)), header_(std::move(header)), data_path_(std::move(data_path)),
        data_offset_(data_offset), max_bytes_(max_bytes), buffers_(std::move(buffers)) {}

  core::Result<std::shared_ptr<const core::Timepoint>> read_reporting(int t, ReadProgress* progress) override {
    if (t < 0 || t >= info_.timepoint_count) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "timepoint " + std::to_string(t) + " does not exist");
    }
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
  core::DatasetInfo info_;
  NrrdHeader header_;
  fs::path data_path_;
  std::uint64_t data_offset_;
  std::size_t max_bytes_;
  std::shared_ptr<BufferPool> buffers_;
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
  auto counts = core::checked_volume_bytes({header.size_x, header.size_y, header.size_z}, header.channels, header.type,
                                           options.max_volume_bytes);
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
                                            options.buffers);
  out.info = std::move(info);
  return out;
}

}  // namespace fluocast::io
