// OME-Zarr (v0.1-v0.4 multiscales, local directory store) and plain zarr v2 arrays.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <system_error>

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>

#include "io/buffer_pool.hpp"
#include "io/ome_zarr.hpp"
#include "io/read_progress.hpp"
#include "io/reader.hpp"
#include "io/source_survey.hpp"

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

core::Error corrupt(const std::string& message) { return core::make_error(core::ErrorCode::kCorruptData, message); }

std::optional<std::string> read_small_text(const fs::path& path) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec || size > (std::uintmax_t{16} << 20)) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  std::string text(static_cast<std::size_t>(size), '\0');
  if (!in.read(text.data(), static_cast<std::streamsize>(text.size()))) return std::nullopt;
  return text;
}

bool has_multiscales(const fs::path& dir) {
  const auto text = read_small_text(dir / ".zattrs");
  return text && text->find("\"multiscales\"") != std::string::npos;
}

// One channel of one (level, timepoint) read box by box from the store.
class ZarrChannelSource final : public core::VoxelSource {
 public:
  ZarrChannelSource(std::shared_ptr<const OmeZarrImage> image, int level, int t, int c)
      : image_(std::move(image)), level_(level), t_(t), c_(c) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    return image_->read_box(level_, t_, c_, origin, size, out);
  }

 private:
  std::shared_ptr<const OmeZarrImage> image_;
  int level_, t_, c_;
};

std::size_t level_timepoint_bytes(const OmeZarrLevel& level, const core::DatasetInfo& info) {
  return static_cast<std::size_t>(level.dims.x) * static_cast<std::size_t>(level.dims.y) *
         static_cast<std::size_t>(level.dims.z) * core::bytes_per_voxel(info.type) *
         static_cast<std::size_t>(std::max(info.channel_count, 1));
}

// Reads each timepoint's channels from level 0 and, for the renderer's pyramid, the coarser
// levels the file stores. A timepoint over `stream_above` bytes is streamed: its channels read
// box by box on demand, and of the file's coarser levels only those that fit together in half
// that much (coarsest first) are read into memory, the others streamed too.
class ZarrTimepointSource final : public ProgressiveSource {
 public:
  ZarrTimepointSource(std::shared_ptr<const OmeZarrImage> image, std::shared_ptr<BufferPool> buffers,
                      std::size_t stream_above, std::size_t streamed_levels_bytes)
      : image_(std::move(image)), buffers_(std::move(buffers)), stream_above_(stream_above),
        streamed_levels_bytes_(streamed_levels_bytes) {}

  core::Result<std::shared_ptr<const core::Timepoint>> read_reporting(int t, ReadProgress* progress) override {
    const core::DatasetInfo& info = image_->info();
    if (t < 0 || t >= info.timepoint_count) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "timepoint " + std::to_string(t) + " does not exist");
    }
    if (progress != nullptr) {
      std::uint64_t total = 0;
      for (const OmeZarrLevel& l : image_->levels()) {
        total += static_cast<std::uint64_t>(l.dims.x) * l.dims.y * l.dims.z * core::bytes_per_voxel(info.type);
      }
      progress->expect(total * static_cast<std::uint64_t>(info.channel_count));
    }
    auto timepoint = std::make_shared<core::Timepoint>();
    timepoint->index = t;
    const auto& levels = image_->levels();
    // Which levels are streamed: all of them when the timepoint is small enough (none), else
    // level 0 and every coarser level that does not fit the dense share.
    std::vector<bool> streamed(levels.size(), false);
    if (stream_above_ > 0 && level_timepoint_bytes(levels.front(), info) > stream_above_) {
      std::size_t dense = 0;
      for (std::size_t l = levels.size(); l-- > 0;) {
        const std::size_t bytes = level_timepoint_bytes(levels[l], info);
        streamed[l] = l == 0 || dense + bytes > stream_above_ / 2;
        if (!streamed[l]) dense += bytes;
      }
    }
    // A streamed timepoint without coarser levels in the file gets them from its open pass.
    SurveyLevels open_levels;
    if (levels.size() == 1 && streamed.front()) {
      open_levels.spacing_um = levels.front().voxel_um;
      open_levels.channels = info.channel_count;
      open_levels.kept_bytes = survey_levels_bytes(streamed_levels_bytes_, stream_above_);
    }
    std::vector<SourceSurvey> surveys;  // their levels only
    const auto read = [&](int level, int c) -> core::Result<std::shared_ptr<core::Volume>> {
      if (streamed[static_cast<std::size_t>(level)]) {
        if (level > 0 || open_levels.kept_bytes == 0) return image_->stream_volume(level, t, c, progress);
        surveys.emplace_back();
        return image_->stream_volume(level, t, c, progress, open_levels, &surveys.back().levels);
      }
      auto volume = image_->read_volume(level, t, c, buffers_, progress);
      if (volume) volume.value()->compute_range();
      return volume;
    };
    for (int c = 0; c < info.channel_count; ++c) {
      auto volume = read(0, c);
      if (!volume) return volume.error();
      timepoint->channels.push_back(std::move(volume.value()));
    }
    attach_survey_levels(*timepoint, surveys);
    // The file's coarser levels travel with the timepoint: the renderer's interactive tier uses
    // them instead of building its own pyramid.
    for (int level = 1; level < static_cast<int>(levels.size()); ++level) {
      std::vector<std::shared_ptr<const core::Volume>> channels;
      for (int c = 0; c < info.channel_count; ++c) {
        auto volume = read(level, c);
        if (!volume) return volume.error();
        channels.push_back(std::move(volume.value()));
      }
      timepoint->levels.push_back(std::move(channels));
    }
    return std::shared_ptr<const core::Timepoint>(std::move(timepoint));
  }

 private:
  std::shared_ptr<const OmeZarrImage> image_;
  std::shared_ptr<BufferPool> buffers_;
  std::size_t stream_above_;
  std::size_t streamed_levels_bytes_;
};

}  // namespace

bool is_zarr_folder(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / ".zattrs", ec) || fs::is_regular_file(dir / ".zarray", ec) ||
         fs::is_regular_file(dir / ".zgroup", ec);
}

core::Result<std::shared_ptr<OmeZarrImage>> OmeZarrImage::open(const fs::path& path, const OpenOptions& options) {
  std::error_code ec;
  fs::path group = path;
  // bioformats2raw layout: the top group lists no multiscales; images are the groups 0, 1, ...
  if (!fs::is_regular_file(group / ".zarray", ec) && !has_multiscales(group)) {
    const fs::path series = group / std::to_string(options.series);
    if (has_multiscales(series)) {
      group = series;
    } else if (!fs::is_regular_file(group / ".zattrs", ec)) {
      return corrupt("a zarr group without .zattrs (no OME multiscales and no array)");
    } else {
      return corrupt(".zattrs: no \"multiscales\" list (not an OME-Zarr image)");
    }
  }
  std::shared_ptr<OmeZarrImage> image(new OmeZarrImage());
  image->max_volume_bytes_ = options.max_volume_bytes;
  OmeMultiscales ms;
  const bool plain_array = fs::is_regular_file(group / ".zarray", ec);
  if (plain_array) {
    auto array = ZarrArray::open(group, "array");
    if (!array) return array.error();
    auto axes = default_axes(array->rank());
    if (!axes) return axes.error();
    ms.axes = std::move(axes.value());
    ms.levels.push_back(ZarrLevel{".", std::vector<double>(ms.axes.size(), 1.0)});
    image->info_.format = "zarr";
  } else {
    const auto text = read_small_text(group / ".zattrs");
    if (!text) return corrupt(".zattrs cannot be read");
    // Axes fix the rank; without them the first level's array does.
    auto parsed = parse_ome_multiscales(*text, 0);
    if (!parsed) return parsed.error();
    if (parsed->axes.empty()) {
      const std::string first_path = parsed->levels.front().path;
      auto first = ZarrArray::open(group / first_path, first_path);
      if (!first) return first.error();
      parsed = parse_ome_multiscales(*text, first->rank());
      if (!parsed) return parsed.error();
    }
    ms = std::move(parsed.value());
    image->info_.format = "ome-zarr";
  }

  const auto& axes = ms.axes;
  for (std::size_t i = 0; i < axes.size(); ++i) {
    const int index = static_cast<int>(i);
    if (axes[i].kind == AxisKind::kTime) image->t_axis_ = index;
    else if (axes[i].kind == AxisKind::kChannel) image->c_axis_ = index;
    else if (axes[i].name == "z") image->z_axis_ = index;
    else if (axes[i].name == "y") image->y_axis_ = index;
    else if (axes[i].name == "x") image->x_axis_ = index;
  }
  if (image->x_axis_ < 0 || image->y_axis_ < 0) return core::make_error(core::ErrorCode::kUnsupported, "the image has no x and y axes");

  for (std::size_t l = 0; l < ms.levels.size(); ++l) {
    const ZarrLevel& level = ms.levels[l];
    auto array = plain_array ? ZarrArray::open(group, "array") : ZarrArray::open(group / level.path, level.path);
    if (!array) return array.error();
    if (array->rank() != static_cast<int>(axes.size())) {
      return corrupt("array \"" + level.path + "\" has " + std::to_string(array->rank()) + " axes, the multiscale " +
                     std::to_string(axes.size()));
    }
    const auto& shape = array->meta().shape;
    const auto extent = [&](int axis) { return axis < 0 ? std::int64_t{1} : shape[static_cast<std::size_t>(axis)]; };
    if (extent(image->x_axis_) > (1 << 20) || extent(image->y_axis_) > (1 << 20) || extent(image->z_axis_) > (1 << 20)) {
      return core::make_error(core::ErrorCode::kResourceExhausted, "array \"" + level.path + "\" is too large per axis");
    }
    const glm::ivec3 dims(static_cast<int>(extent(image->x_axis_)), static_cast<int>(extent(image->y_axis_)),
                          static_cast<int>(extent(image->z_axis_)));
    OmeZarrLevel out{std::move(array.value()), dims, glm::dvec3(1.0)};
    if (!image->levels_.empty()) {
      const OmeZarrLevel& base = image->levels_.front();
      const auto base_extent = [&](int axis) {
        return axis < 0 ? std::int64_t{1} : base.array.meta().shape[static_cast<std::size_t>(axis)];
      };
      const auto level_extent = [&](int axis) {
        return axis < 0 ? std::int64_t{1} : out.array.meta().shape[static_cast<std::size_t>(axis)];
      };
      if (out.array.meta().type != base.array.meta().type || level_extent(image->t_axis_) != base_extent(image->t_axis_) ||
          level_extent(image->c_axis_) != base_extent(image->c_axis_)) {
        return corrupt("resolution level \"" + level.path + "\" differs from level 0 in dtype, channels or timepoints");
      }
      if (glm::any(glm::greaterThan(out.dims, base.dims))) {
        return corrupt("resolution level \"" + level.path + "\" is larger than level 0");
      }
    }
    image->levels_.push_back(std::move(out));
  }

  core::DatasetInfo& info = image->info_;
  const OmeZarrLevel& base = image->levels_.front();
  const auto& shape = base.array.meta().shape;
  info.name = ms.name;
  info.dims = base.dims;
  info.type = base.array.meta().type;
  info.channel_count = image->c_axis_ < 0 ? 1 : static_cast<int>(std::min<std::int64_t>(shape[image->c_axis_], 1 << 20));
  info.timepoint_count = image->t_axis_ < 0 ? 1 : static_cast<int>(std::min<std::int64_t>(shape[image->t_axis_], 1 << 30));
  if (info.channel_count > options.max_channels) {
    return corrupt(std::to_string(info.channel_count) + " channels exceed the limit of " + std::to_string(options.max_channels));
  }
  if (info.timepoint_count > options.max_timepoints) {
    return corrupt(std::to_string(info.timepoint_count) + " timepoints exceed the limit of " +
                   std::to_string(options.max_timepoints));
  }
  // A timepoint that will be streamed is never allocated whole, so the allocation limit does
  // not apply to it (the sizes must still be representable).
  const bool will_stream = options.stream_above_bytes > 0 &&
                           static_cast<double>(info.dims.x) * info.dims.y * info.dims.z * core::bytes_per_voxel(info.type) *
                                   info.channel_count >
                               static_cast<double>(options.stream_above_bytes);
  if (auto bytes = core::checked_volume_bytes(glm::i64vec3(info.dims), 1, info.type,
                                              will_stream ? std::numeric_limits<std::size_t>::max() : options.max_volume_bytes);
      !bytes) {
    return bytes.error();
  }
  // Voxel size: level 0's scale on x/y/z in each axis's unit (no unit: µm, as NGFF tools write).
  const auto um = [&](int axis) -> std::optional<double> {
    if (axis < 0) return std::nullopt;
    const ZarrAxis& a = axes[static_cast<std::size_t>(axis)];
    if (plain_array) return std::nullopt;
    return ms.levels.front().scale[static_cast<std::size_t>(axis)] * a.um_per_unit.value_or(1.0);
  };
  set_voxel_size(info, um(image->x_axis_), um(image->y_axis_), um(image->z_axis_));
  for (std::size_t l = 0; l < image->levels_.size(); ++l) {
    OmeZarrLevel& level = image->levels_[l];
    if (plain_array) {
      level.voxel_um = info.voxel_size_um;
      continue;
    }
    // Each level's physical voxel from its own scale when valid, else by the size ratio.
    const glm::dvec3 ratio = glm::dvec3(base.dims) / glm::dvec3(glm::max(level.dims, glm::ivec3(1)));
    const auto scaled = [&](int axis, double fallback) {
      const auto v = um(axis);
      return info.voxel_size_from_file && v ? ms.levels[l].scale[static_cast<std::size_t>(axis)] *
                                                  axes[static_cast<std::size_t>(axis)].um_per_unit.value_or(1.0)
                                            : fallback;
    };
    level.voxel_um = glm::dvec3(scaled(image->x_axis_, info.voxel_size_um.x * ratio.x),
                                scaled(image->y_axis_, info.voxel_size_um.y * ratio.y),
                                image->z_axis_ < 0 ? info.voxel_size_um.z : scaled(image->z_axis_, info.voxel_size_um.z * ratio.z));
  }
  for (int c = 0; c < info.channel_count; ++c) {
    core::ChannelInfo channel;
    if (static_cast<std::size_t>(c) < ms.channels.size()) channel.name = ms.channels[static_cast<std::size_t>(c)].label;
    info.channels.push_back(std::move(channel));
  }
  std::vector<std::optional<glm::vec3>> colors;
  for (const OmeroChannel& c : ms.channels) {
    if (c.rgb) {
      colors.push_back(glm::vec3(static_cast<float>((*c.rgb >> 16) & 255) / 255.0f,
                                 static_cast<float>((*c.rgb >> 8) & 255) / 255.0f, static_cast<float>(*c.rgb & 255) / 255.0f));
    } else {
      colors.push_back(std::nullopt);
    }
  }
  finish_channels(info, colors);
  return image;
}

core::Status OmeZarrImage::read_box(int level, int t, int c, glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const {
  if (level < 0 || level >= static_cast<int>(levels_.size())) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "no resolution level " + std::to_string(level));
  }
  const ZarrArray& array = levels_[static_cast<std::size_t>(level)].array;
  std::vector<std::int64_t> o(static_cast<std::size_t>(array.rank()), 0), s(static_cast<std::size_t>(array.rank()), 1);
  const auto set = [&](int axis, std::int64_t at, std::int64_t n) {
    if (axis >= 0) {
      o[static_cast<std::size_t>(axis)] = at;
      s[static_cast<std::size_t>(axis)] = n;
    }
  };
  set(t_axis_, t, 1);
  set(c_axis_, c, 1);
  set(z_axis_, origin.z, size.z);
  set(y_axis_, origin.y, size.y);
  set(x_axis_, origin.x, size.x);
  // OME-Zarr orders axes t, c, z, y, x, so the box in array order is already x fastest.
  return array.read_box(o, s, out);
}

glm::ivec3 OmeZarrImage::chunk_dims(int level) const {
  const auto& chunks = levels_.at(static_cast<std::size_t>(level)).array.meta().chunks;
  const auto edge = [&](int axis) { return axis < 0 ? 1 : static_cast<int>(std::min<std::int64_t>(chunks[static_cast<std::size_t>(axis)], 1 << 20)); };
  return {edge(x_axis_), edge(y_axis_), edge(z_axis_)};
}

core::Result<std::shared_ptr<core::Volume>> OmeZarrImage::stream_volume(int level, int t, int c, ReadProgress* progress,
                                                                        const SurveyLevels& levels,
                                                                        std::vector<std::shared_ptr<core::Volume>>* made) const {
  if (level < 0 || level >= static_cast<int>(levels_.size())) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "no resolution level " + std::to_string(level));
  }
  const OmeZarrLevel& l = levels_[static_cast<std::size_t>(level)];
  // The range pass: chunk-aligned boxes, widened along x then y while they stay under the bound,
  // so each chunk is decoded once and little is held at a time. It keeps the coarse range grid
  // (first frames skip empty bricks) and the chunk size (the pyramid build reads by chunks).
  const std::size_t bpv = core::bytes_per_voxel(info_.type);
  glm::ivec3 step = glm::min(chunk_dims(level), l.dims);
  const auto box_bytes = [&](glm::ivec3 s) {
    return static_cast<std::size_t>(s.x) * static_cast<std::size_t>(s.y) * static_cast<std::size_t>(s.z) * bpv;
  };
  while (step.x < l.dims.x && box_bytes({step.x * 2, step.y, step.z}) <= kRangePassBytes) step.x = std::min(step.x * 2, l.dims.x);
  while (step.x >= l.dims.x && step.y < l.dims.y && box_bytes({step.x, step.y * 2, step.z}) <= kRangePassBytes) {
    step.y = std::min(step.y * 2, l.dims.y);
  }
  auto survey = survey_source(std::make_shared<ZarrChannelSource>(shared_from_this(), level, t, c), l.dims, info_.type,
                              step, glm::min(chunk_dims(level), l.dims), progress, levels);
  if (!survey) return survey.error();
  auto volume = surveyed_volume(survey.value(), l.dims, info_.type, l.voxel_um);
  if (made != nullptr) *made = std::move(survey.value().levels);
  return volume;
}

core::Result<std::shared_ptr<core::Volume>> OmeZarrImage::read_volume(int level, int t, int c,
                                                                      const std::shared_ptr<BufferPool>& buffers,
                                                                      ReadProgress* progress) const {
  if (level < 0 || level >= static_cast<int>(levels_.size())) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "no resolution level " + std::to_string(level));
  }
  const OmeZarrLevel& l = levels_[static_cast<std::size_t>(level)];
  auto bytes = core::checked_volume_bytes(glm::i64vec3(l.dims), 1, info_.type, max_volume_bytes_);
  if (!bytes) return bytes.error();
  // read_box writes every voxel (missing chunks as fill_value), so a recycled buffer is fine.
  auto volume = make_volume(buffers, l.dims, info_.type, l.voxel_um);
  if (progress == nullptr) {
    if (auto s = read_box(level, t, c, glm::ivec3(0), l.dims, volume->bytes()); !s) return s.error();
    return volume;
  }
  // Layers of whole chunks along z: each chunk is decoded once, and a cancel is seen after each.
  const int layer = z_axis_ >= 0 ? static_cast<int>(std::max<std::int64_t>(1, l.array.meta().chunks[static_cast<std::size_t>(z_axis_)]))
                                 : l.dims.z;
  const std::size_t slice_bytes = static_cast<std::size_t>(l.dims.x) * l.dims.y * core::bytes_per_voxel(info_.type);
  for (int z = 0; z < l.dims.z; z += layer) {
    const int depth = std::min(layer, l.dims.z - z);
    const std::span<std::byte> out = volume->bytes().subspan(static_cast<std::size_t>(z) * slice_bytes,
                                                             static_cast<std::size_t>(depth) * slice_bytes);
    if (auto s = read_box(level, t, c, {0, 0, z}, {l.dims.x, l.dims.y, depth}, out); !s) return s.error();
    if (auto s = progress->advance(out.size()); !s) return s.error();
  }
  return volume;
}

std::uint64_t OmeZarrImage::chunks_read() const {
  std::uint64_t n = 0;
  for (const auto& l : levels_) n += l.array.chunks_read();
  return n;
}

core::Result<ReaderOutput> read_ome_zarr(const fs::path& path, const OpenOptions& options) {
  auto image = OmeZarrImage::open(path, options);
  if (!image) return image.error();
  ReaderOutput out;
  out.info = image.value()->info();
  out.source = std::make_unique<ZarrTimepointSource>(std::move(image.value()), options.buffers, options.stream_above_bytes,
                                                     options.streamed_levels_bytes);
  return out;
}

}  // namespace fluocast::io
