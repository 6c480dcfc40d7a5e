#include "segment/sparse_mask_file.hpp"

#include <zlib.h>

#include <glm/common.hpp>

#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "io/atomic_file.hpp"

namespace fluocast::segment {

namespace {

static_assert(std::endian::native == std::endian::little, "the sparse mask file is written in host order (little-endian)");

constexpr std::array<char, 8> kMagic{'F', 'C', 'S', 'P', 'M', 'A', 'S', 'K'};
constexpr std::array<char, 8> kEndMagic{'F', 'C', 'S', 'P', 'E', 'N', 'D', '!'};
constexpr std::size_t kBrickVoxels = static_cast<std::size_t>(kSparseBrick) * kSparseBrick * kSparseBrick;
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 3 * 4 + 3 * 8 + 4 + 4;
constexpr std::size_t kRecordBytes = 4 + 4 + 8 + 8 + 8 + 8 + 3 * 4 + 3 * 4 + 4;  // before the payload
constexpr std::size_t kTrailerBytes = 8 + 4;

// Appends plain values (host order, checked little-endian above).
class Bytes {
 public:
  template <typename T> void put(T value) {
    const auto* p = reinterpret_cast<const std::byte*>(&value);
    data_.insert(data_.end(), p, p + sizeof(T));
  }
  void put_raw(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::byte*>(p);
    data_.insert(data_.end(), b, b + n);
  }
  std::uint32_t crc() const { return static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(data_.data()), static_cast<uInt>(data_.size()))); }
  std::span<const std::byte> span() const { return data_; }
  void clear() { data_.clear(); }

 private:
  std::vector<std::byte> data_;
};

// Reads plain values from a buffer read from the file.
class Reader {
 public:
  explicit Reader(std::span<const std::byte> bytes) : bytes_(bytes) {}
  template <typename T> T get() {
    T value;
    std::memcpy(&value, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return value;
  }

 private:
  std::span<const std::byte> bytes_;
  std::size_t at_ = 0;
};

core::Error damaged(const std::string& what) {
  return core::make_error(core::ErrorCode::kInvalidArgument, "the stored selection is damaged: " + what);
}

std::string dims_text(glm::ivec3 d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

std::uint32_t crc_of(std::uint32_t crc, std::span<const std::byte> bytes) {
  return static_cast<std::uint32_t>(crc32(crc, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(bytes.size())));
}

// The sums a brick's voxels give (intensities aside): a stored brick must agree with its record.
MaskSums voxel_sums(const std::vector<std::uint8_t>& voxels, glm::ivec3 origin) {
  MaskSums sums;
  std::size_t i = 0;
  for (int z = 0; z < kSparseBrick; ++z)
    for (int y = 0; y < kSparseBrick; ++y)
      for (int x = 0; x < kSparseBrick; ++x, ++i) {
        const std::uint8_t v = voxels[i];
        if (v == 0) continue;
        ++sums.nonzero;
        sums.value_sum += v;
        if (v < kSelectedLevel) continue;
        ++sums.selected;
        const glm::ivec3 p = origin + glm::ivec3(x, y, z);
        sums.lo = glm::min(sums.lo, p);
        sums.hi = glm::max(sums.hi, p);
      }
  return sums;
}

}  // namespace

core::Status write_sparse_mask(const std::filesystem::path& path, const SparseMask& mask) {
  auto file = io::AtomicFileWriter::create(path);
  if (!file) return file.error();
  Bytes header;
  header.put_raw(kMagic.data(), kMagic.size());
  header.put<std::uint32_t>(kSparseMaskFileVersion);
  header.put<std::uint32_t>(kSparseBrick);
  for (int a = 0; a < 3; ++a) header.put<std::int32_t>(mask.dims()[a]);
  for (int a = 0; a < 3; ++a) header.put<double>(mask.spacing_um()[a]);
  header.put<std::uint32_t>(static_cast<std::uint32_t>(mask.allocated_bricks()));
  header.put<std::uint32_t>(header.crc());
  if (auto s = file->write(header.span()); !s) return s;

  // One brick at a time: the record and its compressed voxels.
  std::vector<Bytef> payload(compressBound(static_cast<uLong>(kBrickVoxels)));
  Bytes record;
  core::Status status;
  mask.for_each_brick([&](std::uint32_t index, const SparseMask::Brick& brick) {
    if (!status) return;
    uLongf packed = static_cast<uLongf>(payload.size());
    if (compress2(payload.data(), &packed, brick.voxels.data(), static_cast<uLong>(brick.voxels.size()), 1) != Z_OK) {
      status = core::make_error(core::ErrorCode::kInternal, "compressing a mask brick failed");
      return;
    }
    record.clear();
    record.put<std::uint32_t>(index);
    record.put<std::uint32_t>(static_cast<std::uint32_t>(packed));
    record.put<std::uint64_t>(brick.sums.selected);
    record.put<std::uint64_t>(brick.sums.nonzero);
    record.put<std::uint64_t>(brick.sums.value_sum);
    record.put<double>(brick.sums.intensity_sum);
    for (int a = 0; a < 3; ++a) record.put<std::int32_t>(brick.sums.lo[a]);
    for (int a = 0; a < 3; ++a) record.put<std::int32_t>(brick.sums.hi[a]);
    const std::span<const std::byte> packed_bytes(reinterpret_cast<const std::byte*>(payload.data()), packed);
    record.put<std::uint32_t>(crc_of(crc_of(0, record.span()), packed_bytes));
    status = file->write(record.span());
    if (status) status = file->write(packed_bytes);
  });
  if (!status) return status;
  Bytes trailer;
  trailer.put_raw(kEndMagic.data(), kEndMagic.size());
  trailer.put<std::uint32_t>(static_cast<std::uint32_t>(mask.allocated_bricks()));
  if (auto s = file->write(trailer.span()); !s) return s;
  return file->commit();
}

core::Result<std::shared_ptr<const SparseMask>> read_sparse_mask(const std::filesystem::path& path, glm::ivec3 dims,
                                                                 std::size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::make_error(core::ErrorCode::kNotFound, "no stored selection");
  std::error_code ec;
  const auto file_size = std::filesystem::file_size(path, ec);
  if (ec) return core::make_error(core::ErrorCode::kIo, "the stored selection cannot be read");
  const auto read = [&](std::span<std::byte> into) {
    in.read(reinterpret_cast<char*>(into.data()), static_cast<std::streamsize>(into.size()));
    return static_cast<std::size_t>(in.gcount()) == into.size();
  };

  std::array<std::byte, kHeaderBytes> header{};
  if (!read(header)) {
    return damaged("it ends inside its header (" + std::to_string(file_size) + " bytes)");
  }
  if (std::memcmp(header.data(), kMagic.data(), kMagic.size()) != 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the stored selection is not a fluocast sparse mask");
  }
  Reader h(std::span<const std::byte>(header).subspan(kMagic.size()));
  const auto version = h.get<std::uint32_t>();
  if (version != kSparseMaskFileVersion) {
    return core::make_error(core::ErrorCode::kUnsupported, "the stored selection has format version " + std::to_string(version) +
                                                               "; this server reads version " +
                                                               std::to_string(kSparseMaskFileVersion));
  }
  const auto edge = h.get<std::uint32_t>();
  glm::ivec3 stored_dims;
  for (int a = 0; a < 3; ++a) stored_dims[a] = h.get<std::int32_t>();
  glm::dvec3 spacing;
  for (int a = 0; a < 3; ++a) spacing[a] = h.get<double>();
  const auto count = h.get<std::uint32_t>();
  const auto header_crc = h.get<std::uint32_t>();
  if (header_crc != crc_of(0, std::span<const std::byte>(header).first(kHeaderBytes - 4))) {
    return damaged("its header fails its checksum");
  }
  if (edge != static_cast<std::uint32_t>(kSparseBrick)) {
    return core::make_error(core::ErrorCode::kUnsupported, "the stored selection has bricks of " + std::to_string(edge) +
                                                               " voxels; this server uses " + std::to_string(kSparseBrick));
  }
  if (stored_dims != dims) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "the stored selection is " + dims_text(stored_dims) +
                                                                   " voxels, the channel " + dims_text(dims));
  }
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(spacing[a]) || spacing[a] <= 0.0) return damaged("its voxel size is not positive");
  }
  const SparseMask grid(dims, spacing);
  if (count > grid.brick_count()) return damaged("it claims more bricks than the volume has");
  const std::size_t need = static_cast<std::size_t>(count) * (SparseMask::brick_bytes() + kSparseEntryBytes);
  if (need > max_bytes) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            "the stored selection holds " + std::to_string(need >> 20) + " MiB of mask bricks, more than the " +
                                std::to_string(max_bytes >> 20) + " MiB a selection may hold");
  }

  std::vector<std::pair<std::uint32_t, std::shared_ptr<const SparseMask::Brick>>> bricks;
  bricks.reserve(count);
  const uLong payload_bound = compressBound(static_cast<uLong>(kBrickVoxels));
  std::vector<std::byte> payload;
  std::array<std::byte, kRecordBytes> record{};
  for (std::uint32_t b = 0; b < count; ++b) {
    const std::string which = "brick " + std::to_string(b + 1) + " of " + std::to_string(count);
    if (!read(record)) return damaged("it ends at " + which + " (truncated)");
    Reader r(record);
    const auto index = r.get<std::uint32_t>();
    const auto packed = r.get<std::uint32_t>();
    MaskSums sums;
    sums.selected = static_cast<std::size_t>(r.get<std::uint64_t>());
    sums.nonzero = static_cast<std::size_t>(r.get<std::uint64_t>());
    sums.value_sum = r.get<std::uint64_t>();
    sums.intensity_sum = r.get<double>();
    for (int a = 0; a < 3; ++a) sums.lo[a] = r.get<std::int32_t>();
    for (int a = 0; a < 3; ++a) sums.hi[a] = r.get<std::int32_t>();
    const auto crc = r.get<std::uint32_t>();
    if (packed == 0 || packed > payload_bound) return damaged(which + " has an impossible size");
    payload.resize(packed);
    if (!read(payload)) return damaged("it ends inside " + which + " (truncated)");
    if (crc != crc_of(crc_of(0, std::span<const std::byte>(record).first(kRecordBytes - 4)), payload)) {
      return damaged(which + " fails its checksum");
    }
    auto brick = std::make_shared<SparseMask::Brick>();
    brick->voxels.resize(kBrickVoxels);
    uLongf unpacked = static_cast<uLongf>(kBrickVoxels);
    if (uncompress(brick->voxels.data(), &unpacked, reinterpret_cast<const Bytef*>(payload.data()), packed) != Z_OK ||
        unpacked != kBrickVoxels) {
      return damaged(which + " does not decompress to a brick");
    }
    if (index >= grid.brick_count()) return damaged(which + " lies outside the volume");
    const MaskSums counted = voxel_sums(brick->voxels, grid.brick_origin(index));
    if (counted.selected != sums.selected || counted.nonzero != sums.nonzero || counted.value_sum != sums.value_sum ||
        (sums.selected > 0 && (counted.lo != sums.lo || counted.hi != sums.hi)) || sums.nonzero == 0 ||
        !std::isfinite(sums.intensity_sum)) {
      return damaged(which + " does not match its sums");
    }
    brick->sums = sums;
    bricks.emplace_back(index, std::move(brick));
  }
  std::array<std::byte, kTrailerBytes> trailer{};
  if (!read(trailer)) return damaged("it ends before its trailer (truncated)");
  Reader t(std::span<const std::byte>(trailer).subspan(kEndMagic.size()));
  if (std::memcmp(trailer.data(), kEndMagic.data(), kEndMagic.size()) != 0 || t.get<std::uint32_t>() != count) {
    return damaged("its trailer is wrong");
  }
  if (in.peek() != std::ifstream::traits_type::eof()) return damaged("it has bytes after its trailer");
  auto mask = SparseMask::from_bricks(dims, spacing, std::move(bricks));
  if (!mask) return damaged(mask.error().message);
  return mask;
}

}  // namespace fluocast::segment
