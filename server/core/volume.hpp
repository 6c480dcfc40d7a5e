#pragma once
// One channel of one timepoint: a dense x-fastest 3D array with physical voxel size, or a
// streamed one (dims, type and range only) whose voxels a VoxelSource reads box by box, for
// channels larger than the host budget.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "core/result.hpp"

namespace fluocast::core {

enum class DataType : std::uint8_t { kU8, kU16, kF32 };

std::size_t bytes_per_voxel(DataType type);
const char* data_type_name(DataType type);  // "u8", "u16", "f32"

// Reads boxes of a channel that is not held in memory (OME-Zarr chunks, TIFF strips).
// Implementations are thread-safe: the render thread's loaders and session jobs read at once.
class VoxelSource {
 public:
  virtual ~VoxelSource() = default;
  // Voxels [origin, origin + size) (inside the channel), x fastest, into `out`, which holds
  // exactly size.x*size.y*size.z voxels. Errors (a truncated chunk) are values, never throws.
  virtual Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const = 0;
};

class Volume {
 public:
  Volume() = default;
  // A streamed volume: no storage (bytes() and as() are empty); read_box() goes to `source`.
  // The reader sets the range (set_range) from metadata or one bounded streaming pass.
  static Volume streamed(glm::ivec3 dims, DataType type, glm::dvec3 spacing_um, std::shared_ptr<const VoxelSource> source);
  // Allocates zeroed storage. Callers validate sizes first (see checked_voxel_count).
  Volume(glm::ivec3 dims, DataType type, glm::dvec3 spacing_um = {1.0, 1.0, 1.0});
  // Adopts `storage` (a recycled buffer), resized to fit: existing bytes are kept, not zeroed, so
  // the caller must write every voxel. Lets readers reuse memory of evicted timepoints.
  Volume(glm::ivec3 dims, DataType type, glm::dvec3 spacing_um, std::vector<std::byte> storage);
  // Hands the storage back for recycling; the volume is left without data.
  std::vector<std::byte> release_bytes();

  glm::ivec3 dims() const { return dims_; }
  DataType type() const { return type_; }
  glm::dvec3 spacing_um() const { return spacing_um_; }
  void set_spacing_um(glm::dvec3 spacing) { spacing_um_ = spacing; }
  std::size_t voxel_count() const;
  std::size_t byte_size() const { return bytes_.size(); }  // host bytes held (0 when streamed)
  bool is_streamed() const { return source_ != nullptr; }
  const std::shared_ptr<const VoxelSource>& source() const { return source_; }
  // Copies the box [origin, origin + size) (inside dims) x fastest into `out` (exactly its
  // voxels): from storage, or through the source when streamed.
  Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const;

  // Bits that carry data (e.g. 12 of 16). 0 = unknown; compute_range() fills it in from the max.
  int significant_bits() const { return significant_bits_; }
  void set_significant_bits(int bits) { significant_bits_ = bits; }

  // True data range in storage units (for floats: finite values only).
  double min_value() const { return min_value_; }
  double max_value() const { return max_value_; }
  // Scans the storage; a streamed volume keeps the range its reader set.
  void compute_range();
  void set_range(double min_value, double max_value);
  // Normalizing factor of SPEC §1: storage max / data max, so 12-bit data is not dark.
  // For u8 always 1; for u16 65535/max; for f32 1/max (floats are normalized by their max).
  double intensity_scale() const;

  std::span<std::byte> bytes() { return bytes_; }
  std::span<const std::byte> bytes() const { return bytes_; }
  // Empty for a streamed volume (callers that need every voxel check is_streamed()).
  template <typename T> std::span<T> as() { return {reinterpret_cast<T*>(bytes_.data()), bytes_.size() / sizeof(T)}; }
  template <typename T> std::span<const T> as() const {
    return {reinterpret_cast<const T*>(bytes_.data()), bytes_.size() / sizeof(T)};
  }
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * dims_.y + y) * dims_.x + x;
  }
  // Voxel value normalized to [0,1] by the storage range (u8/255, u16/65535, f32 raw).
  double normalized(int x, int y, int z) const;
  // Raw voxel value in storage units (a streamed volume reads the voxel: NaN when that fails).
  double raw(int x, int y, int z) const;

 private:
  glm::ivec3 dims_{0};
  DataType type_ = DataType::kU8;
  glm::dvec3 spacing_um_{1.0};
  int significant_bits_ = 0;
  double min_value_ = 0.0;
  double max_value_ = 0.0;
  std::vector<std::byte> bytes_;
  std::shared_ptr<const VoxelSource> source_;
};

// dims.x*dims.y*dims.z*channels*bytes, or an error when a dimension is non-positive or the
// total exceeds max_bytes. Readers call this before allocating anything.
Result<std::size_t> checked_volume_bytes(glm::i64vec3 dims, std::int64_t channels, DataType type,
                                         std::size_t max_bytes);

}  // namespace fluocast::core
