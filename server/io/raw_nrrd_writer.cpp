#include "io/raw_nrrd_writer.hpp"

#include <bit>
#include <cstdio>

namespace fluocast::io {

namespace {

const char* nrrd_type(core::DataType type) {
  switch (type) {
    case core::DataType::kU8: return "uint8";
    case core::DataType::kU16: return "uint16";
    case core::DataType::kF32: return "float";
  }
  return "uint8";
}

std::string exact(double value) {
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", value);  // read back to the same double
  return text;
}

}  // namespace

core::Result<RawNrrdWriter> RawNrrdWriter::create(const std::filesystem::path& target, glm::ivec3 dims,
                                                  core::DataType type, glm::dvec3 spacing_um, std::string what,
                                                  std::uint64_t reserve_bytes) {
  static_assert(std::endian::native == std::endian::little, "the header says little-endian");
  if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0) {
    return core::make_error(core::ErrorCode::kInvalidArgument, what + " has no voxels");
  }
  const std::uint64_t voxel_bytes = static_cast<std::uint64_t>(dims.x) * static_cast<std::uint64_t>(dims.y) *
                                    static_cast<std::uint64_t>(dims.z) * core::bytes_per_voxel(type);
  const std::string header = "NRRD0004\n# fluocast: a derived channel\ntype: " + std::string(nrrd_type(type)) +
                             "\ndimension: 3\nsizes: " + std::to_string(dims.x) + " " + std::to_string(dims.y) + " " +
                             std::to_string(dims.z) + "\nspacings: " + exact(spacing_um.x) + " " +
                             exact(spacing_um.y) + " " + exact(spacing_um.z) +
                             "\nkinds: domain domain domain\nencoding: raw\nendian: little\n\n";
  const std::filesystem::path folder = target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  if (auto s = require_free_space(folder, voxel_bytes + header.size(), what, reserve_bytes); !s) return s.error();
  auto file = AtomicFileWriter::create(target);
  if (!file) return core::make_error(file.error().code, "cannot create the file for " + what);
  RawNrrdWriter writer(std::move(*file), voxel_bytes, header.size(), std::move(what));
  if (auto s = writer.file_.write(std::as_bytes(std::span(header.data(), header.size()))); !s) {
    return core::make_error(s.error().code, "cannot write " + writer.what_);
  }
  return writer;
}

core::Status RawNrrdWriter::write(std::span<const std::byte> voxels) {
  if (file_.written() - header_bytes_ + voxels.size() > voxel_bytes_) {
    return core::make_error(core::ErrorCode::kInternal, "more voxels than " + what_ + " holds");
  }
  if (auto s = file_.write(voxels); !s) return core::make_error(s.error().code, "cannot write " + what_ + " (is the disk full?)");
  return {};
}

core::Status RawNrrdWriter::commit() {
  if (file_.written() - header_bytes_ != voxel_bytes_) {
    return core::make_error(core::ErrorCode::kInternal, what_ + " is missing voxels");
  }
  if (auto s = file_.commit(); !s) return core::make_error(s.error().code, "cannot finish " + what_);
  return {};
}

}  // namespace fluocast::io
