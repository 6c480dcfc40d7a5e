#include "segment/selection_export.hpp"

#include <cstdint>

#include "io/tiff_plane_writer.hpp"
#include "segment/mask_stats.hpp"

namespace fluocast::segment {

core::Status write_selection_tiff(const std::filesystem::path& path, const core::Volume& mask) {
  if (mask.type() != core::DataType::kU8 || mask.voxel_count() == 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "mask must be a non-empty u8 volume");
  }
  const glm::ivec3 dims = mask.dims();
  return io::write_tiff_planes(path, dims, mask.spacing_um(), core::DataType::kU8,
                               [&mask, dims](int z, std::span<std::byte> plane) -> core::Status {
                                 if (auto s = mask.read_box({0, 0, z}, {dims.x, dims.y, 1}, plane); !s) return s;
                                 for (std::byte& v : plane) {
                                   v = static_cast<std::uint8_t>(v) >= kSelectedLevel ? std::byte{255} : std::byte{0};
                                 }
                                 return {};
                               });
}

}  // namespace fluocast::segment
