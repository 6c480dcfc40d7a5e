#include "io/plane_source.hpp"

#include "io/source_survey.hpp"

#include <algorithm>
#include <cmath>
#include <list>
#include <map>
#include <mutex>

namespace fluocast::io {

namespace {

// Decodes page `ref` of a layout (sample ref.sample) into `out` (one plane of `info`'s size).
core::Status decode_plane(TiffFile& file, const PlaneRef& ref, const core::DatasetInfo& info, std::span<std::byte> out) {
  auto moved = ref.ifd_offset != 0 ? file.set_directory_offset(ref.ifd_offset) : file.set_directory(ref.ifd_index);
  if (!moved) return moved.error();
  auto page = file.page();
  if (!page) return page.error();
  auto type = page->data_type();
  if (!type) return file.error(type.error().code, type.error().message);
  if (static_cast<int>(page->width) != info.dims.x || static_cast<int>(page->height) != info.dims.y || type.value() != info.type) {
    return file.error(core::ErrorCode::kCorruptData, "a page differs in size or type from the dataset");
  }
  if (ref.sample >= page->samples) return file.error(core::ErrorCode::kCorruptData, "a page has fewer samples than channels");
  std::vector<std::byte*> outputs(page->samples, nullptr);
  outputs[static_cast<std::size_t>(ref.sample)] = out.data();
  return file.read_page(*page, outputs);
}

// One channel of one timepoint read plane by plane. Decoded planes are kept in a small LRU
// (kPlaneCacheBytes, at least two planes) since neighbouring bricks read the same planes; the
// open files and the cache are shared by every read under one mutex (a TiffFile serves one
// thread at a time).
class TiffChannelSource final : public core::VoxelSource {
 public:
  static constexpr std::size_t kPlaneCacheBytes = std::size_t{16} << 20;
  static constexpr std::size_t kMaxOpenFiles = 32;

  TiffChannelSource(core::DatasetInfo info, std::shared_ptr<const TiffLayout> layout, int t, int c, std::size_t max_alloc)
      : info_(std::move(info)), layout_(std::move(layout)), t_(t), c_(c), max_alloc_(max_alloc) {}

  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    const std::size_t bpv = core::bytes_per_voxel(info_.type);
    const std::size_t row = static_cast<std::size_t>(size.x) * bpv;
    std::lock_guard lock(mutex_);
    std::byte* dst = out.data();
    for (int z = origin.z; z < origin.z + size.z; ++z) {
      auto plane = plane_locked(z);
      if (!plane) return plane.error();
      const std::byte* src = plane.value()->data();
      for (int y = origin.y; y < origin.y + size.y; ++y) {
        const std::size_t at = (static_cast<std::size_t>(y) * static_cast<std::size_t>(info_.dims.x) + static_cast<std::size_t>(origin.x)) * bpv;
        std::copy(src + at, src + at + row, dst);
        dst += row;
      }
    }
    return {};
  }

 private:
  core::Result<std::shared_ptr<const Bytes>> plane_locked(int z) const {
    for (auto it = planes_.begin(); it != planes_.end(); ++it) {
      if (it->first == z) {
        planes_.splice(planes_.begin(), planes_, it);
        return planes_.front().second;
      }
    }
    const std::size_t plane_bytes =
        static_cast<std::size_t>(info_.dims.x) * static_cast<std::size_t>(info_.dims.y) * core::bytes_per_voxel(info_.type);
    const std::size_t keep = std::max<std::size_t>(2, kPlaneCacheBytes / std::max<std::size_t>(plane_bytes, 1));
    while (planes_.size() >= keep) planes_.pop_back();
    const PlaneRef& ref = layout_->planes.at((static_cast<std::size_t>(t_) * info_.channel_count + c_) * info_.dims.z + z);
    auto& file = files_[ref.file];
    if (!file) {
      // A section folder has a file per plane: keep a bounded number open.
      if (files_.size() > kMaxOpenFiles) {
        files_.erase(files_.begin() == files_.find(ref.file) ? std::next(files_.begin()) : files_.begin());
      }
      auto opened = TiffFile::open(layout_->files.at(static_cast<std::size_t>(ref.file)), max_alloc_);
      if (!opened) return opened.error();
      file = std::make_unique<TiffFile>(std::move(opened.value()));
    }
    auto plane = std::make_shared<Bytes>(plane_bytes);
    if (auto s = decode_plane(*file, ref, info_, *plane); !s) {
      files_.erase(ref.file);  // reopen next time: libtiff's state after a failure is not trusted
      return s.error();
    }
    planes_.emplace_front(z, plane);
    return std::shared_ptr<const Bytes>(std::move(plane));
  }

  core::DatasetInfo info_;
  std::shared_ptr<const TiffLayout> layout_;
  int t_, c_;
  std::size_t max_alloc_;
  mutable std::mutex mutex_;
  mutable std::map<int, std::unique_ptr<TiffFile>> files_;
  mutable std::list<std::pair<int, std::shared_ptr<const Bytes>>> planes_;  // front = most recent
};

// Files the channels of one reduced resolution read from the file as the timepoint's next level,
// with the base channels' significant bits and their own value ranges.
void append_level(core::Timepoint& timepoint, std::vector<std::shared_ptr<core::Volume>>& reduced) {
  std::vector<std::shared_ptr<const core::Volume>> level_channels;
  for (std::size_t c = 0; c < reduced.size(); ++c) {
    reduced[c]->set_significant_bits(timepoint.channels[c]->significant_bits());
    reduced[c]->compute_range();
    level_channels.push_back(std::move(reduced[c]));
  }
  timepoint.levels.push_back(std::move(level_channels));
}

}  // namespace

TiffPlaneSource::TiffPlaneSource(core::DatasetInfo info, TiffLayout layout, std::size_t max_volume_bytes,
                                 std::shared_ptr<BufferPool> buffers, std::size_t stream_above_bytes,
                                 std::size_t streamed_levels_bytes)
    : info_(std::move(info)), layout_(std::move(layout)), max_volume_bytes_(max_volume_bytes),
      buffers_(std::move(buffers)), stream_above_bytes_(stream_above_bytes), streamed_levels_bytes_(streamed_levels_bytes) {
  if (stream_above_bytes_ > 0) shared_layout_ = std::make_shared<const TiffLayout>(layout_);
}

core::Result<std::shared_ptr<const core::Timepoint>> TiffPlaneSource::read_streamed(int t, ReadProgress* progress) {
  auto timepoint = std::make_shared<core::Timepoint>();
  timepoint->index = t;
  const std::size_t plane_bytes =
      static_cast<std::size_t>(info_.dims.x) * static_cast<std::size_t>(info_.dims.y) * core::bytes_per_voxel(info_.type);
  // The range pass counts (reduced resolutions read whole are not counted).
  expect_bytes(progress, static_cast<std::uint64_t>(plane_bytes) * static_cast<std::uint64_t>(info_.dims.z) *
                             static_cast<std::uint64_t>(info_.channel_count));
  // Without reduced resolutions in the file, the range pass also makes the coarse levels.
  SurveyLevels levels;
  if (layout_.levels.empty()) {
    levels.spacing_um = info_.voxel_size_um;
    levels.channels = info_.channel_count;
    levels.kept_bytes = survey_levels_bytes(streamed_levels_bytes_, stream_above_bytes_);
  }
  std::vector<SourceSurvey> surveys;
  for (int c = 0; c < info_.channel_count; ++c) {
    // The range pass: every plane once, one plane in memory at a time (a few, for the levels'
    // blocks; the source's cache aside); it keeps the coarse range grid, and planes are the cheap read box.
    const glm::ivec3 plane{info_.dims.x, info_.dims.y, 1};
    auto survey = survey_source(std::make_shared<TiffChannelSource>(info_, shared_layout_, t, c, max_volume_bytes_),
                                info_.dims, info_.type, plane, plane, progress, levels);
    if (!survey) return survey.error();
    timepoint->channels.push_back(surveyed_volume(survey.value(), info_.dims, info_.type, info_.voxel_size_um));
    surveys.push_back(std::move(survey.value()));
  }
  attach_survey_levels(*timepoint, surveys);
  // Reduced resolutions (pyramidal OME-TIFF) in memory when they fit half of the streaming bound.
  std::size_t dense = 0;
  const glm::dvec3 extent = glm::dvec3(info_.dims) * info_.voxel_size_um;
  for (const TiffLevel& level : layout_.levels) {
    const glm::ivec3 dims{level.width, level.height, info_.dims.z};
    const std::size_t bytes = static_cast<std::size_t>(dims.x) * static_cast<std::size_t>(dims.y) *
                              static_cast<std::size_t>(dims.z) * core::bytes_per_voxel(info_.type) *
                              static_cast<std::size_t>(info_.channel_count);
    if (dense + bytes > stream_above_bytes_ / 2) continue;  // finest first: a coarser one may fit
    std::vector<std::shared_ptr<core::Volume>> reduced;
    for (int c = 0; c < info_.channel_count; ++c) {
      reduced.push_back(std::make_shared<core::Volume>(dims, info_.type, extent / glm::dvec3(dims)));
    }
    if (!read_planes(t, &level, dims, reduced)) {
      timepoint->levels.clear();
      break;
    }
    dense += bytes;
    append_level(*timepoint, reduced);
  }
  return std::shared_ptr<const core::Timepoint>(std::move(timepoint));
}

core::Result<std::shared_ptr<const core::Timepoint>> TiffPlaneSource::read_reporting(int t, ReadProgress* progress) {
  const int channels = info_.channel_count;
  if (t < 0 || t >= info_.timepoint_count) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "timepoint " + std::to_string(t) + " does not exist");
  }
  if (stream_above_bytes_ > 0 && static_cast<double>(info_.bytes_per_timepoint()) > static_cast<double>(stream_above_bytes_)) {
    return read_streamed(t, progress);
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
    append_level(*timepoint, reduced);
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
