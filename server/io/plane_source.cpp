#include "io/plane_source.hpp"

#include <algorithm>
#include <map>

namespace fluocast::io {

TiffPlaneSource::TiffPlaneSource(core::DatasetInfo info, TiffLayout layout, std::size_t max_volume_bytes,
                                 std::shared_ptr<BufferPool> buffers)
    : info_(std::move(info)), layout_(std::move(layout)), max_volume_bytes_(max_volume_bytes),
      buffers_(std::move(buffers)) {}

core::Result<std::shared_ptr<const core::Timepoint>> TiffPlaneSource::read_reporting(int t, ReadProgress* progress) {
  const int channels = info_.channel_count;
  if (t < 0 || t >= info_.timepoint_count) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "timepoint " + std::to_string(t) + " does not exist");
  }
  auto bytes = core::checked_volume_bytes(glm::i64vec3(info_.dims), channels, info_.type, max_volume_bytes_);
  if (!bytes) return bytes.error();
  if (progress != nullptr) {
    // Every level's planes count, so the fraction reaches 1 only when the timepoint is read.
    const std::uint64_t bytes_per_xy = static_cast<std::uint64_t>(channels) * info_.dims.z *
                                                 core::bytes_per_voxel(info_.type);
    std::uint64_t total = bytes.value();
    for (const TiffLevel& level : layout_.levels) {
      total += static_cast<std::uint64_t>(level.width) * level.height * bytes_per_xy;
    }
    progress->expect(total);
  }

  std::vector<std::shared_ptr<core::Volume>> volumes;
  for (int c = 0; c < channels; ++c) {
    // Every voxel is written below (pages cover whole planes), so a recycled buffer is fine.
    volumes.push_back(make_volume(buffers_, info_.dims, info_.type, info_.voxel_size_um));
  }
  if (auto status = read_planes(t, nullptr, info_.dims, volumes, progress); !status) return status.error();
  auto timepoint = std::make_shared<core::Timepoint>();
  timepoint->index = t;
  for (auto& volume : volumes) {
    volume->compute_range();
    timepoint->channels.push_back(std::move(volume));
  }
  // Reduced resolutions: optional, so one that cannot be read leaves the renderer to build its
  // own levels instead of failing the timepoint.
  const glm::dvec3 extent = glm::dvec3(info_.dims) * info_.voxel_size_um;
  for (const TiffLevel& level : layout_.levels) {
    const glm::ivec3 dims{level.width, level.height, info_.dims.z};
    std::vector<std::shared_ptr<core::Volume>> reduced;
    for (int c = 0; c < channels; ++c) {
      reduced.push_back(std::make_shared<core::Volume>(dims, info_.type, extent / glm::dvec3(dims)));
    }
    if (auto status = read_planes(t, &level, dims, reduced, progress); !status) {
      if (status.error().code == core::ErrorCode::kCancelled) return status.error();
      timepoint->levels.clear();
      break;
    }
    std::vector<std::shared_ptr<const core::Volume>> level_channels;
    for (int c = 0; c < channels; ++c) {
      auto& volume = reduced[static_cast<std::size_t>(c)];
      volume->set_significant_bits(timepoint->channels[static_cast<std::size_t>(c)]->significant_bits());
      volume->compute_range();
      level_channels.push_back(std::move(volume));
    }
    timepoint->levels.push_back(std::move(level_channels));
  }
  return std::shared_ptr<const core::Timepoint>(std::move(timepoint));
}

core::Status TiffPlaneSource::read_planes(int t, const TiffLevel* level, glm::ivec3 dims,
                                          const std::vector<std::shared_ptr<core::Volume>>& volumes,
                                          ReadProgress* progress) const {
  const int channels = info_.channel_count;
  const int depth = info_.dims.z;
  const std::size_t plane_bytes = static_cast<std::size_t>(dims.x) * dims.y * core::bytes_per_voxel(info_.type);

  // Group planes by file, then by page, so each file is opened and each page decoded once.
  struct Target { int sample; int channel; int z; };
  std::map<int, std::map<std::pair<std::uint64_t, int>, std::vector<Target>>> by_file;
  for (int c = 0; c < channels; ++c) {
    for (int z = 0; z < depth; ++z) {
      const auto index = (static_cast<std::size_t>(t) * channels + c) * depth + z;
      const PlaneRef& ref = layout_.planes.at(index);
      by_file[ref.file][{ref.ifd_offset, ref.ifd_index}].push_back({ref.sample, c, z});
    }
  }
  if (auto s = check_cancelled(progress); !s) return s.error();
  for (const auto& [file_index, pages] : by_file) {
    auto file = TiffFile::open(layout_.files.at(static_cast<std::size_t>(file_index)), max_volume_bytes_);
    if (!file) return file.error();
    for (const auto& [page_key, targets] : pages) {
      const auto [offset, index] = page_key;
      auto moved = offset != 0 ? file->set_directory_offset(offset) : file->set_directory(index);
      if (!moved) return moved.error();
      if (level != nullptr) {
        auto subs = file->sub_ifd_offsets(kMaxSubIfds);
        if (!subs) return subs.error();
        if (level->sub_ifd >= static_cast<int>(subs->size())) {
          return file->error(core::ErrorCode::kCorruptData, "a page lacks reduced resolution " + std::to_string(level->sub_ifd + 1));
        }
        if (auto sub = file->set_directory_offset((*subs)[static_cast<std::size_t>(level->sub_ifd)]); !sub) return sub.error();
      }
      auto page = file->page();
      if (!page) return page.error();
      auto type = page->data_type();
      if (!type) return file->error(type.error().code, type.error().message);
      if (static_cast<int>(page->width) != dims.x || static_cast<int>(page->height) != dims.y || type.value() != info_.type) {
        return file->error(core::ErrorCode::kCorruptData,
                           "a page is " + std::to_string(page->width) + "x" + std::to_string(page->height) + " " +
                               core::data_type_name(type.value()) + " but the dataset is " + std::to_string(dims.x) +
                               "x" + std::to_string(dims.y) + " " + core::data_type_name(info_.type) +
                               (level != nullptr ? " at this resolution" : ""));
      }
      std::vector<std::byte*> outputs(page->samples, nullptr);
      for (const Target& target : targets) {
        if (target.sample >= page->samples) {
          return file->error(core::ErrorCode::kCorruptData, "a page has fewer samples than channels");
        }
        outputs[static_cast<std::size_t>(target.sample)] =
            volumes[static_cast<std::size_t>(target.channel)]->bytes().data() +
            static_cast<std::size_t>(target.z) * plane_bytes;
      }
      auto status = file->read_page(*page, outputs);
      if (!status) return status.error();
      if (auto counted = advance_bytes(progress, plane_bytes * targets.size()); !counted) return counted.error();
    }
  }
  return {};
}

}  // namespace fluocast::io
