// Folders: a stack of numbered 2D TIFF sections (one z each, natural order), or a time series
// of files (one timepoint each) named by the number after "_T" (FluoRender's convention), by a
// leading "t", or in natural order. Opening a series parses the first file only; the others
// are listed (names, order) and each is parsed and checked against the first when first read,
// so opening 200 timepoints costs about what opening one does.
#include <algorithm>
#include <limits>
#include <mutex>
#include <system_error>

#include "io/plane_source.hpp"
#include "io/reader.hpp"
#include "io/text_utils.hpp"

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

bool supported_extension(const std::string& ext) {
  return ext == ".tif" || ext == ".tiff" || ext == ".lsm" || ext == ".oib" || ext == ".oif" || ext == ".nrrd";
}

// The number after the last "_T"/"_t" followed by digits, and the name with it removed.
std::optional<std::pair<long long, std::string>> underscore_t_number(const std::string& name) {
  for (std::size_t i = name.size(); i-- > 1;) {
    if ((name[i] == 'T' || name[i] == 't') && name[i - 1] == '_' && i + 1 < name.size() &&
        std::isdigit(static_cast<unsigned char>(name[i + 1]))) {
      std::size_t end = i + 1;
      while (end < name.size() && std::isdigit(static_cast<unsigned char>(name[end]))) ++end;
      if (end - i - 1 > 9) return std::nullopt;
      const long long n = *parse_integer(std::string_view(name).substr(i + 1, end - i - 1));
      return std::pair{n, name.substr(0, i - 1) + "\x01" + name.substr(end)};
    }
  }
  return std::nullopt;
}

std::optional<std::pair<long long, std::string>> leading_t_number(const std::string& name) {
  if (name.size() < 2 || (name[0] != 't' && name[0] != 'T') || !std::isdigit(static_cast<unsigned char>(name[1]))) {
    return std::nullopt;
  }
  std::size_t end = 1;
  while (end < name.size() && std::isdigit(static_cast<unsigned char>(name[end]))) ++end;
  if (end - 1 > 9) return std::nullopt;
  return std::pair{*parse_integer(std::string_view(name).substr(1, end - 1)), name.substr(end)};
}

// Orders files by a number pattern when every name fits it with the same remainder.
template <typename Pattern>
std::optional<std::vector<fs::path>> order_by(const std::vector<fs::path>& files, Pattern pattern) {
  std::vector<std::pair<long long, fs::path>> numbered;
  std::optional<std::string> rest;
  for (const auto& f : files) {
    auto match = pattern(f.filename().string());
    if (!match || (rest && *rest != match->second)) return std::nullopt;
    rest = match->second;
    numbered.emplace_back(match->first, f);
  }
  std::sort(numbered.begin(), numbered.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (std::size_t i = 1; i < numbered.size(); ++i) {
    if (numbered[i].first == numbered[i - 1].first) return std::nullopt;
  }
  std::vector<fs::path> ordered;
  for (auto& [n, f] : numbered) ordered.push_back(std::move(f));
  return ordered;
}

class SeriesSource final : public ProgressiveSource {
 public:
  SeriesSource(std::vector<fs::path> files, core::DatasetInfo first_info,
               std::unique_ptr<core::TimepointSource> first_source, OpenOptions options)
      : files_(std::move(files)), first_info_(std::move(first_info)), first_(std::move(first_source)),
        options_(options) {}

  core::Result<std::shared_ptr<const core::Timepoint>> read_reporting(int t, ReadProgress* progress) override {
    if (t < 0 || t >= static_cast<int>(files_.size())) {
      return core::make_error(core::ErrorCode::kInvalidArgument, "timepoint " + std::to_string(t) + " does not exist");
    }
    std::unique_ptr<core::TimepointSource> reader;
    core::TimepointSource* source = first_.get();
    if (t != 0) {
      const fs::path& file = files_[static_cast<std::size_t>(t)];
      auto opened = read_file(file, options_);
      if (!opened) return opened.error();
      const core::DatasetInfo& info = opened->info;
      if (info.dims != first_info_.dims || info.channel_count != first_info_.channel_count ||
          info.type != first_info_.type || info.timepoint_count != 1) {
        return core::make_error(core::ErrorCode::kCorruptData,
                                file.filename().string() + ": timepoint " + std::to_string(t) +
                                    " differs from the first file (" + std::to_string(info.dims.x) + "x" +
                                    std::to_string(info.dims.y) + "x" + std::to_string(info.dims.z) + ", " +
                                    std::to_string(info.channel_count) + " channels, " +
                                    core::data_type_name(info.type) + ")");
      }
      reader = std::move(opened->source);
      source = reader.get();
    }
    auto tp = read_timepoint(*source, 0, progress);
    if (!tp) return tp.error();
    if (tp.value()->index == t) return tp;
    auto renumbered = std::make_shared<core::Timepoint>(*tp.value());
    renumbered->index = t;
    return std::shared_ptr<const core::Timepoint>(std::move(renumbered));
  }

 private:
  std::vector<fs::path> files_;
  core::DatasetInfo first_info_;
  std::unique_ptr<core::TimepointSource> first_;  // thread-safe: readers open per read
  OpenOptions options_;
};

}  // namespace

core::Result<ReaderOutput> read_folder(const fs::path& folder, const OpenOptions& options) {
  const std::string name = folder.filename().empty() ? folder.parent_path().filename().string() : folder.filename().string();
  std::error_code ec;
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string file = entry.path().filename().string();
    if (file.empty() || file[0] == '.' || !entry.is_regular_file(ec)) continue;
    if (supported_extension(to_lower(entry.path().extension().string()))) files.push_back(entry.path());
    if (files.size() > static_cast<std::size_t>(options.max_timepoints) + 1u && files.size() > (1u << 20)) break;
  }
  if (ec) return core::make_error(core::ErrorCode::kIo, name + ": the folder cannot be listed");
  if (files.empty()) return core::make_error(core::ErrorCode::kNotFound, name + ": the folder holds no supported files");
  {
    // Sort by precomputed names: path::filename() allocates, and a comparison sort calls it often.
    std::vector<std::pair<std::string, fs::path>> named;
    named.reserve(files.size());
    for (auto& f : files) named.emplace_back(f.filename().string(), std::move(f));
    std::sort(named.begin(), named.end(), [](const auto& a, const auto& b) { return natural_less(a.first, b.first); });
    for (std::size_t i = 0; i < named.size(); ++i) files[i] = std::move(named[i].second);
  }
  // Files of the first file's extension only (a folder may also hold notes or thumbnails).
  const std::string ext = to_lower(files.front().extension().string());
  std::erase_if(files, [&](const fs::path& f) { return to_lower(f.extension().string()) != ext; });

  if (files.size() == 1) {
    auto single = read_file(files.front(), options);
    if (single) single->info.name = name;
    return single;
  }
  auto by_t = order_by(files, underscore_t_number);
  if (!by_t) by_t = order_by(files, leading_t_number);
  const bool named_series = by_t.has_value();
  std::vector<fs::path> ordered = named_series ? *by_t : files;

  auto first = read_file(ordered.front(), options);
  if (!first) return first.error();
  const bool first_is_section = first->info.dims.z == 1 && first->info.timepoint_count == 1 &&
                                (first->info.format == "tiff" || first->info.format == "imagej");
  if (!named_series && first_is_section) {
    // Numbered 2D sections: each file is one z; pages must all match the first.
    if (static_cast<long long>(ordered.size()) > (1 << 20)) {
      return core::make_error(core::ErrorCode::kResourceExhausted, name + ": too many sections");
    }
    core::DatasetInfo info = first->info;
    info.name = name;
    info.format = "tiff-sequence";
    info.dims.z = static_cast<int>(ordered.size());
    // A timepoint over the streaming bound (issue #9 p3) is streamed plane by plane (one file per
    // plane), never allocated whole: no allocation limit for it.
    const bool streamed = options.stream_above_bytes > 0 &&
                          static_cast<double>(info.bytes_per_timepoint()) > static_cast<double>(options.stream_above_bytes);
    auto bytes = core::checked_volume_bytes(glm::i64vec3(info.dims), info.channel_count, info.type,
                                            streamed ? std::numeric_limits<std::size_t>::max() : options.max_volume_bytes);
    if (!bytes) return core::make_error(bytes.error().code, name + ": " + bytes.error().message);
    // A section's resolution gives x and y; sections carry no z spacing.
    set_voxel_size(info, info.voxel_size_from_file ? std::optional<double>(info.voxel_size_um.x) : std::nullopt,
                   info.voxel_size_from_file ? std::optional<double>(info.voxel_size_um.y) : std::nullopt, std::nullopt);
    TiffLayout layout;
    for (const auto& f : ordered) layout.files.push_back(TiffInput{f, {}, f.filename().string()});
    for (int c = 0; c < info.channel_count; ++c) {
      for (std::size_t z = 0; z < ordered.size(); ++z) layout.planes.push_back({static_cast<int>(z), 0, 0, c});
    }
    ReaderOutput out;
    out.declared_bits = first->declared_bits;
    out.source = std::make_unique<TiffPlaneSource>(info, std::move(layout), options.max_volume_bytes, options.buffers,
                                                   options.stream_above_bytes, options.streamed_levels_bytes);
    out.info = std::move(info);
    return out;
  }
  if (first->info.timepoint_count != 1) {
    return core::make_error(core::ErrorCode::kUnsupported,
                            name + ": a time series of files that each hold several timepoints is not supported");
  }
  if (static_cast<long long>(ordered.size()) > options.max_timepoints) {
    return core::make_error(core::ErrorCode::kResourceExhausted,
                            name + ": " + std::to_string(ordered.size()) + " timepoints exceed the limit of " +
                                std::to_string(options.max_timepoints));
  }
  core::DatasetInfo info = first->info;
  info.name = name;
  info.timepoint_count = static_cast<int>(ordered.size());
  ReaderOutput out;
  out.declared_bits = first->declared_bits;
  out.source = std::make_unique<SeriesSource>(std::move(ordered), first->info, std::move(first->source), options);
  out.info = std::move(info);
  return out;
}

}  // namespace fluocast::io
