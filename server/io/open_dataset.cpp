#include "io/open_dataset.hpp"

#include <algorithm>
#include <bit>
#include <fstream>
#include <mutex>
#include <system_error>

#include "io/ome_zarr.hpp"
#include "io/read_progress.hpp"
#include "io/reader.hpp"
#include "io/text_utils.hpp"
#include "io/tiff_file.hpp"

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

// Hands out the timepoint read while opening once, then reads from storage like any other:
// the store's cache (not this wrapper) decides what stays in memory.
class FirstTimepointSource final : public core::TimepointSource {
 public:
  FirstTimepointSource(std::unique_ptr<core::TimepointSource> inner, std::shared_ptr<const core::Timepoint> first)
      : inner_(std::move(inner)), first_(std::move(first)) {}
  core::Result<std::shared_ptr<const core::Timepoint>> read(int t) override {
    if (t == 0) {
      std::lock_guard lock(mutex_);
      if (first_) return std::move(first_);
    }
    return inner_->read(t);
  }

 private:
  std::unique_ptr<core::TimepointSource> inner_;
  std::mutex mutex_;
  std::shared_ptr<const core::Timepoint> first_;
};

std::string lower_extension(const fs::path& path) { return to_lower(path.extension().string()); }

}  // namespace

void finish_channels(core::DatasetInfo& info, const std::vector<std::optional<glm::vec3>>& file_colors) {
  info.channels.resize(static_cast<std::size_t>(std::max(info.channel_count, 0)));
  for (std::size_t i = 0; i < info.channels.size(); ++i) {
    core::ChannelInfo& channel = info.channels[i];
    if (channel.name.empty()) channel.name = "Channel " + std::to_string(i + 1);
    if (channel.excitation_nm && *channel.excitation_nm > 0.0) {
      channel.color = core::color_for_excitation(*channel.excitation_nm);
    } else if (i < file_colors.size() && file_colors[i]) {
      channel.color = *file_colors[i];
    } else {
      channel.color = core::default_channel_color(static_cast<int>(i), info.channel_count);
    }
  }
}

void set_voxel_size(core::DatasetInfo& info, std::optional<double> x_um, std::optional<double> y_um,
                    std::optional<double> z_um) {
  const auto valid = [](std::optional<double> v) { return v && plausible_voxel_um(*v); };
  const bool xy = valid(x_um) && valid(y_um);
  const bool z = valid(z_um);
  if (xy && (z || info.dims.z <= 1)) {
    // A single slice has no z spacing; use the xy size so the slab is not drawn flattened.
    info.voxel_size_um = {*x_um, *y_um, z ? *z_um : *x_um};
    info.voxel_size_from_file = true;
  } else {
    info.voxel_size_um = {1.0, 1.0, 1.0};
    info.voxel_size_from_file = false;
  }
}

core::Result<ReaderOutput> read_file(const fs::path& path, const OpenOptions& options) {
  const std::string name = path.filename().string();
  std::ifstream stream(path, std::ios::binary);
  if (!stream) return core::make_error(core::ErrorCode::kNotFound, name + ": cannot be opened");
  std::array<char, 8> head{};
  stream.read(head.data(), head.size());
  const auto got = static_cast<std::size_t>(std::max<std::streamsize>(stream.gcount(), 0));
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(head.data()), got);
  static constexpr unsigned char kOle[8] = {0xD0, 0xCF, 0x11, 0xE0, 0xA1, 0xB1, 0x1A, 0xE1};
  if (has_tiff_signature(bytes)) return read_tiff_family(path, options);
  if (got == 8 && std::equal(head.begin(), head.end(), reinterpret_cast<const char*>(kOle))) return read_oib(path, options);
  if (got >= 4 && std::string_view(head.data(), 4) == "NRRD") return read_nrrd(path, options);
  const std::string ext = lower_extension(path);
  if (ext == ".oif") return read_oif(path, options);
  if (got == 0) return core::make_error(core::ErrorCode::kCorruptData, name + ": the file is empty");
  return core::make_error(core::ErrorCode::kUnsupported,
                          name + ": unrecognized format (supported: TIFF, ImageJ, OME-TIFF, LSM, OIB, OIF, NRRD; OME-Zarr folders)");
}

core::Result<std::shared_ptr<core::Dataset>> open_dataset(const std::string& path_text, const OpenOptions& options,
                                                          ReadProgress* progress) {
  const fs::path path(path_text);
  std::error_code ec;
  const auto status = fs::status(path, ec);
  const std::string name = path.filename().empty() ? path.parent_path().filename().string() : path.filename().string();
  if (ec || !fs::exists(status)) return core::make_error(core::ErrorCode::kNotFound, name + ": no such file or folder");
  auto read = !fs::is_directory(status) ? read_file(path, options)
              : is_zarr_folder(path)      ? read_ome_zarr(path, options)
                                          : read_folder(path, options);
  if (!read) return read.error();
  if (auto s = check_cancelled(progress); !s) return s.error();
  ReaderOutput out = std::move(read).value();
  core::DatasetInfo& info = out.info;
  if (info.name.empty()) info.name = name;

  std::shared_ptr<const core::Timepoint> first;
  if (options.read_first_timepoint) {
    auto tp = read_timepoint(*out.source, 0, progress);
    if (!tp) return tp.error();
    first = tp.value();
    double max_value = 0.0;
    for (const auto& channel : first->channels) max_value = std::max(max_value, channel->max_value());
    if (info.type == core::DataType::kF32) {
      info.significant_bits = 32;
    } else {
      const int detected = std::max(1, static_cast<int>(std::bit_width(static_cast<std::uint32_t>(max_value))));
      const int storage = static_cast<int>(core::bytes_per_voxel(info.type) * 8);
      // A declared depth (12 of 16) wins when the data fits in it: it is the acquisition's depth.
      info.significant_bits = out.declared_bits && *out.declared_bits >= detected && *out.declared_bits <= storage
                                  ? *out.declared_bits
                                  : detected;
    }
  } else {
    info.significant_bits = out.declared_bits.value_or(static_cast<int>(core::bytes_per_voxel(info.type) * 8));
  }
  auto source = std::make_unique<FirstTimepointSource>(std::move(out.source), std::move(first));
  return std::make_shared<core::Dataset>(std::move(info), std::move(source));
}

}  // namespace fluocast::io
