// TIFF-based single files: plain multipage stacks, ImageJ hyperstacks, OME-TIFF and Zeiss LSM.
// Each flavour only decides metadata and the (t, c, z) -> (file, page, sample) layout; the
// pixels are read by TiffPlaneSource.
#include <cmath>
#include <fstream>
#include <limits>
#include <map>

#include "io/imagej_metadata.hpp"
#include "io/lsm_metadata.hpp"
#include "io/ome_metadata.hpp"
#include "io/plane_source.hpp"
#include "io/reader.hpp"
#include "io/text_utils.hpp"

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxPages = 1 << 20;

core::Error file_error(const std::string& name, core::ErrorCode code, const std::string& what) {
  return core::make_error(code, name + ": " + what);
}

struct OpenedTiff {
  TiffFile file;
  std::vector<std::uint64_t> offsets;
  std::vector<TiffPage> pages;  // one per offset
  TiffPage first;
};

core::Result<OpenedTiff> open_tiff(const TiffInput& input, std::size_t max_bytes) {
  auto file = TiffFile::open(input, max_bytes);
  if (!file) return file.error();
  auto pages = file->pages(kMaxPages);
  if (!pages) return pages.error();
  OpenedTiff opened{std::move(file).value(), {}, {}, pages->front().second};
  for (auto& [offset, page] : pages.value()) {
    opened.offsets.push_back(offset);
    opened.pages.push_back(std::move(page));
  }
  // The first page's tags (ImageDescription, LSM info) are read from the current directory.
  auto first = opened.file.set_directory_offset(opened.offsets.front());
  if (!first) return first.error();
  return opened;
}

// The size and type of the dataset's planes; every page used must match (checked again on read).
core::Status check_same_layout(TiffFile& file, const TiffPage& a, const TiffPage& b, int page_number) {
  if (a.width != b.width || a.height != b.height || a.samples != b.samples || a.bits != b.bits ||
      a.sample_format != b.sample_format) {
    return file.error(core::ErrorCode::kUnsupported,
                      "page " + std::to_string(page_number) + " is " + std::to_string(b.width) + "x" +
                          std::to_string(b.height) + " with " + std::to_string(b.samples) + " samples of " +
                          std::to_string(b.bits) + " bits, unlike the first page (" + std::to_string(a.width) + "x" +
                          std::to_string(a.height) + ", " + std::to_string(a.samples) + " of " +
                          std::to_string(a.bits) + ")");
  }
  return {};
}

// Micrometres per pixel from X/YResolution. Resolution unit "none" carries no physical size;
// 72 and 96 dpi are what non-microscopy software writes by default, not a calibration.
std::optional<double> resolution_um(std::optional<double> pixels_per_unit, std::uint16_t unit,
                                    std::optional<double> unit_um_override) {
  if (!pixels_per_unit || *pixels_per_unit <= 0.0) return std::nullopt;
  double unit_um = 0.0;
  if (unit_um_override) {
    unit_um = *unit_um_override;
  } else if (unit == 2) {
    if (*pixels_per_unit == 72.0 || *pixels_per_unit == 96.0) return std::nullopt;
    unit_um = 25400.0;
  } else if (unit == 3) {
    unit_um = 10000.0;
  } else {
    return std::nullopt;
  }
  const double um = unit_um / *pixels_per_unit;
  return plausible_voxel_um(um) ? std::optional<double>(um) : std::nullopt;
}

core::Result<core::DataType> page_type(TiffFile& file, const TiffPage& page) {
  auto type = page.data_type();
  if (!type) return file.error(type.error().code, type.error().message);
  return type.value();
}

core::Status check_counts(const std::string& name, long long x, long long y, long long z, long long c, long long t,
                          const OpenOptions& options, core::DataType type) {
  if (c > options.max_channels) {
    return file_error(name, core::ErrorCode::kResourceExhausted,
                      std::to_string(c) + " channels exceed the limit of " + std::to_string(options.max_channels));
  }
  if (t > options.max_timepoints) {
    return file_error(name, core::ErrorCode::kResourceExhausted,
                      std::to_string(t) + " timepoints exceed the limit of " + std::to_string(options.max_timepoints));
  }
  if (x > (1 << 30) || y > (1 << 30) || z > (1 << 30)) {
    return file_error(name, core::ErrorCode::kResourceExhausted, "declared dimensions are absurdly large");
  }
  // A timepoint that will be streamed (issue #9 p3) is never allocated whole: no allocation limit.
  const bool streamed = options.stream_above_bytes > 0 &&
                        static_cast<double>(x) * static_cast<double>(y) * static_cast<double>(z) * static_cast<double>(c) *
                                static_cast<double>(core::bytes_per_voxel(type)) >
                            static_cast<double>(options.stream_above_bytes);
  auto bytes = core::checked_volume_bytes({x, y, z}, c, type,
                                          streamed ? std::numeric_limits<std::size_t>::max() : options.max_volume_bytes);
  if (!bytes) return file_error(name, bytes.error().code, bytes.error().message);
  return {};
}

core::DatasetInfo base_info(const std::string& name, const char* format, const TiffPage& page, core::DataType type) {
  core::DatasetInfo info;
  info.name = name;
  info.format = format;
  info.dims = {static_cast<int>(page.width), static_cast<int>(page.height), 1};
  info.type = type;
  return info;
}

// Image pages only: reduced-resolution images and thumbnails (NewSubfileType bit 0) are skipped.
core::Result<std::vector<std::uint64_t>> image_pages(OpenedTiff& tiff) {
  std::vector<std::uint64_t> pages;
  for (std::size_t i = 0; i < tiff.offsets.size(); ++i) {
    const TiffPage& page = tiff.pages[i];
    if (page.subfile_type & 1u) continue;
    auto same = check_same_layout(tiff.file, tiff.first, page, static_cast<int>(i));
    if (!same) return same.error();
    pages.push_back(tiff.offsets[i]);
  }
  return pages;
}

core::Result<ReaderOutput> finish(core::DatasetInfo info, TiffLayout layout, const OpenOptions& options,
                                  std::optional<int> declared_bits = std::nullopt) {
  ReaderOutput out;
  out.declared_bits = declared_bits;
  out.source = std::make_unique<TiffPlaneSource>(info, std::move(layout), options.max_volume_bytes, options.buffers,
                                                 options.stream_above_bytes, options.streamed_levels_bytes);
  out.info = std::move(info);
  return out;
}

// ---- plain multipage TIFF: pages are z, samples are channels -----------------------------------
core::Result<ReaderOutput> read_plain(OpenedTiff& tiff, const TiffInput& input, const OpenOptions& options) {
  const std::string& name = input.name;
  auto type = page_type(tiff.file, tiff.first);
  if (!type) return type.error();
  auto pages = image_pages(tiff);
  if (!pages) return pages.error();
  const long long depth = static_cast<long long>(pages->size());
  auto counts = check_counts(name, tiff.first.width, tiff.first.height, depth, tiff.first.samples, 1, options,
                             type.value());
  if (!counts) return counts.error();
  core::DatasetInfo info = base_info(name, "tiff", tiff.first, type.value());
  info.dims.z = static_cast<int>(depth);
  info.channel_count = tiff.first.samples;
  info.timepoint_count = 1;
  info.channels.resize(static_cast<std::size_t>(info.channel_count));
  set_voxel_size(info, resolution_um(tiff.first.x_resolution, tiff.first.resolution_unit, std::nullopt),
                 resolution_um(tiff.first.y_resolution, tiff.first.resolution_unit, std::nullopt), std::nullopt);
  finish_channels(info);
  TiffLayout layout;
  layout.files.push_back(input);
  for (int c = 0; c < info.channel_count; ++c) {
    for (long long z = 0; z < depth; ++z) layout.planes.push_back({0, (*pages)[static_cast<std::size_t>(z)], -1, c});
  }
  return finish(std::move(info), std::move(layout), options);
}

// ---- ImageJ hyperstack: planes ordered c fastest, then z, then t --------------------------------
core::Result<ReaderOutput> read_imagej(OpenedTiff& tiff, const TiffInput& input, const ImageJMetadata& ij,
                                       const OpenOptions& options) {
  const std::string& name = input.name;
  auto type = page_type(tiff.file, tiff.first);
  if (!type) return type.error();
  auto pages = image_pages(tiff);
  if (!pages) return pages.error();
  const bool rgb = tiff.first.samples > 1;
  const long long c = rgb ? tiff.first.samples : ij.channels;
  const long long z = ij.slices, t = ij.frames;
  if (c <= 0 || z <= 0 || t <= 0 || ij.images <= 0) {
    return file_error(name, core::ErrorCode::kCorruptData, "ImageJ metadata declares a non-positive count");
  }
  const long long planes_per_page = rgb ? 1 : c;  // RGB: one page holds all channels
  if ((rgb ? z * t : c * z * t) != ij.images) {
    return file_error(name, core::ErrorCode::kCorruptData,
                      "ImageJ metadata is inconsistent: images=" + std::to_string(ij.images) + " but channels=" +
                          std::to_string(ij.channels) + " x slices=" + std::to_string(z) + " x frames=" +
                          std::to_string(t));
  }
  if (static_cast<long long>(pages->size()) < ij.images) {
    return file_error(name, core::ErrorCode::kUnsupported,
                      "ImageJ metadata declares " + std::to_string(ij.images) + " images but the file holds " +
                          std::to_string(pages->size()) + " pages (raw-appended ImageJ stacks are not supported)");
  }
  auto counts = check_counts(name, tiff.first.width, tiff.first.height, z, c, t, options, type.value());
  if (!counts) return counts.error();
  core::DatasetInfo info = base_info(name, "imagej", tiff.first, type.value());
  info.dims.z = static_cast<int>(z);
  info.channel_count = static_cast<int>(c);
  info.timepoint_count = static_cast<int>(t);
  info.channels.resize(static_cast<std::size_t>(c));
  if (ij.frame_interval_s) info.time_interval_s = *ij.frame_interval_s;
  const std::optional<double> unit_um = ij.unit.empty() ? std::nullopt : micrometres_per_unit(ij.unit);
  const auto x = resolution_um(tiff.first.x_resolution, unit_um ? 1 : tiff.first.resolution_unit, unit_um);
  const auto y = resolution_um(tiff.first.y_resolution, unit_um ? 1 : tiff.first.resolution_unit, unit_um);
  std::optional<double> z_um;
  if (ij.spacing && unit_um && plausible_voxel_um(*ij.spacing * *unit_um)) z_um = *ij.spacing * *unit_um;
  set_voxel_size(info, x, y, z_um);
  finish_channels(info);
  TiffLayout layout;
  layout.files.push_back(input);
  for (long long ti = 0; ti < t; ++ti) {
    for (long long ci = 0; ci < c; ++ci) {
      for (long long zi = 0; zi < z; ++zi) {
        const long long page = (ti * z + zi) * planes_per_page + (rgb ? 0 : ci);
        layout.planes.push_back({0, (*pages)[static_cast<std::size_t>(page)], -1, rgb ? static_cast<int>(ci) : 0});
      }
    }
  }
  return finish(std::move(info), std::move(layout), options);
}

// ---- OME-TIFF --------------------------------------------------------------------------------
// Pyramidal OME-TIFF keeps each plane's reduced resolutions in its SubIFDs, finest first; the
// first plane's describe them (x and y shrink, the depth is kept). They are optional: any that
// cannot be used is left out and the renderer builds its own levels. A page that turns out to
// lack them is found when a timepoint is read.
std::vector<TiffLevel> sub_ifd_levels(OpenedTiff& tiff, const PlaneRef& first_plane) {
  std::vector<TiffLevel> levels;
  if (first_plane.file != 0 || first_plane.ifd_offset == 0) return levels;
  if (!tiff.file.set_directory_offset(first_plane.ifd_offset)) return levels;
  auto subs = tiff.file.sub_ifd_offsets(kMaxSubIfds);
  auto base = tiff.file.page();
  auto base_type = base ? base->data_type() : core::Result<core::DataType>(core::DataType::kU8);
  if (subs && base && base_type) {
    std::uint32_t width = base->width;
    std::uint32_t height = base->height;
    for (std::size_t l = 0; l < subs->size(); ++l) {
      if (!tiff.file.set_directory_offset((*subs)[l])) break;
      auto page = tiff.file.page();
      if (!page) break;
      auto type = page->data_type();
      const bool smaller = page->width <= width && page->height <= height && (page->width < width || page->height < height);
      if (!type || type.value() != base_type.value() || page->samples != base->samples || !smaller) break;
      width = page->width;
      height = page->height;
      levels.push_back({static_cast<int>(l), static_cast<int>(width), static_cast<int>(height)});
    }
  }
  (void)tiff.file.set_directory_offset(tiff.offsets.front());
  return levels;
}

core::Result<ReaderOutput> read_ome(OpenedTiff& tiff, const TiffInput& input, const fs::path& path,
                                    const OpenOptions& options) {
  const std::string& name = input.name;
  auto meta = parse_ome_xml(tiff.first.description);
  if (!meta) return file_error(name, meta.error().code, meta.error().message);
  if (options.series < 0 || options.series >= static_cast<int>(meta->images.size())) {
    return file_error(name, core::ErrorCode::kNotFound,
                      "series " + std::to_string(options.series) + " does not exist (the file has " +
                          std::to_string(meta->images.size()) + ")");
  }
  const OmeImage& image = meta->images[static_cast<std::size_t>(options.series)];
  for (const auto& ch : image.channels) {
    if (ch.samples_per_pixel != 1) {
      return file_error(name, core::ErrorCode::kUnsupported, "OME-TIFF with RGB channels is not supported");
    }
  }
  auto type = page_type(tiff.file, tiff.first);
  if (!type) return type.error();
  const char* expected = type.value() == core::DataType::kU8 ? "uint8" : type.value() == core::DataType::kU16 ? "uint16" : "float";
  if (!image.pixel_type.empty() && image.pixel_type != expected) {
    return file_error(name, core::ErrorCode::kCorruptData,
                      "OME-XML says " + image.pixel_type + " but the pages hold " + expected + " samples");
  }
  if (image.size_x != tiff.first.width || image.size_y != tiff.first.height) {
    return file_error(name, core::ErrorCode::kCorruptData,
                      "OME-XML says " + std::to_string(image.size_x) + "x" + std::to_string(image.size_y) +
                          " but the first page is " + std::to_string(tiff.first.width) + "x" +
                          std::to_string(tiff.first.height));
  }
  auto counts = check_counts(name, image.size_x, image.size_y, image.size_z, image.size_c, image.size_time, options,
                             type.value());
  if (!counts) return counts.error();
  if (tiff.first.samples != 1) {
    return file_error(name, core::ErrorCode::kUnsupported, "OME-TIFF pages with several samples are not supported");
  }

  const long long Z = image.size_z, C = image.size_c, T = image.size_time;
  const long long total = Z * C * T;
  // Linear plane number in DimensionOrder -> (z, c, t).
  auto size_of = [&](char axis) { return axis == 'Z' ? Z : axis == 'C' ? C : T; };
  const std::string order = image.dimension_order.substr(2);
  auto plane_of = [&](long long z, long long c, long long t) {
    long long index = 0, stride = 1;
    for (char axis : order) {
      index += (axis == 'Z' ? z : axis == 'C' ? c : t) * stride;
      stride *= size_of(axis);
    }
    return index;
  };
  TiffLayout layout;
  layout.files.push_back(input);
  std::map<std::string, int> file_index{{"", 0}, {path.filename().string(), 0}};
  std::vector<std::vector<std::uint64_t>> file_pages{tiff.offsets};
  std::vector<PlaneRef> by_plane(static_cast<std::size_t>(total), PlaneRef{-1, 0, -1, 0});

  std::vector<OmeTiffData> blocks = image.tiff_data;
  if (blocks.empty()) blocks.push_back({});  // no TiffData: planes fill the IFDs in order
  for (const OmeTiffData& block : blocks) {
    auto known = file_index.find(block.file_name);
    int file = 0;
    if (known != file_index.end()) {
      file = known->second;
    } else {
      // Companion files must sit beside this one: a bare file name, no directories.
      const fs::path companion(block.file_name);
      if (companion.has_parent_path() || block.file_name == "." || block.file_name == "..") {
        return file_error(name, core::ErrorCode::kPermissionDenied,
                          "OME-XML refers to a file outside its folder (" + companion.filename().string() + ")");
      }
      TiffInput other{path.parent_path() / companion, {}, companion.string()};
      auto opened = TiffFile::open(other, options.max_volume_bytes);
      if (!opened) return file_error(name, opened.error().code, "companion file: " + opened.error().message);
      auto offsets = opened->directory_offsets(kMaxPages);
      if (!offsets) return offsets.error();
      file = static_cast<int>(layout.files.size());
      layout.files.push_back(other);
      file_pages.push_back(std::move(offsets).value());
      file_index[block.file_name] = file;
    }
    if (block.first_z >= Z || block.first_c >= C || block.first_t >= T) {
      return file_error(name, core::ErrorCode::kCorruptData, "a TiffData block starts outside the image");
    }
    const long long first = plane_of(block.first_z, block.first_c, block.first_t);
    const auto& pages = file_pages[static_cast<std::size_t>(file)];
    long long count = block.plane_count ? *block.plane_count
                      : block.ifd_given ? 1
                                        : std::min<long long>(total - first, static_cast<long long>(pages.size()) - block.ifd);
    if (first + count > total || block.ifd + count > static_cast<long long>(pages.size())) {
      return file_error(name, core::ErrorCode::kCorruptData,
                        "a TiffData block maps " + std::to_string(count) + " planes from page " +
                            std::to_string(block.ifd) + " but " + layout.files[static_cast<std::size_t>(file)].name +
                            " has " + std::to_string(pages.size()) + " pages");
    }
    for (long long i = 0; i < count; ++i) {
      by_plane[static_cast<std::size_t>(first + i)] = {file, pages[static_cast<std::size_t>(block.ifd + i)], -1, 0};
    }
  }
  for (long long t = 0; t < T; ++t) {
    for (long long c = 0; c < C; ++c) {
      for (long long z = 0; z < Z; ++z) {
        const PlaneRef& ref = by_plane[static_cast<std::size_t>(plane_of(z, c, t))];
        if (ref.file < 0) {
          return file_error(name, core::ErrorCode::kCorruptData,
                            "OME-XML maps no page to plane z=" + std::to_string(z) + " c=" + std::to_string(c) +
                                " t=" + std::to_string(t));
        }
        layout.planes.push_back(ref);
      }
    }
  }

  if (!layout.planes.empty()) layout.levels = sub_ifd_levels(tiff, layout.planes.front());

  core::DatasetInfo info = base_info(name, "ome-tiff", tiff.first, type.value());
  info.dims.z = static_cast<int>(Z);
  info.channel_count = static_cast<int>(C);
  info.timepoint_count = static_cast<int>(T);
  if (image.time_increment_s) info.time_interval_s = *image.time_increment_s;
  info.channels.resize(static_cast<std::size_t>(C));
  std::vector<std::optional<glm::vec3>> colors(static_cast<std::size_t>(C));
  for (std::size_t i = 0; i < image.channels.size() && i < info.channels.size(); ++i) {
    const OmeChannel& src = image.channels[i];
    info.channels[i].name = src.name;
    info.channels[i].excitation_nm = src.excitation_nm;
    info.channels[i].emission_nm = src.emission_nm;
    if (src.rgba && *src.rgba != 0xFFFFFFFFu) {
      const std::uint32_t v = *src.rgba;
      colors[i] = glm::vec3(((v >> 24) & 255u) / 255.0f, ((v >> 16) & 255u) / 255.0f, ((v >> 8) & 255u) / 255.0f);
    }
  }
  set_voxel_size(info, image.physical_x_um, image.physical_y_um, image.physical_z_um);
  finish_channels(info, colors);
  return finish(std::move(info), std::move(layout), options);
}

// ---- Zeiss LSM: each image page is one z (and t) with all channels as samples ---------------
core::Result<ReaderOutput> read_lsm(OpenedTiff& tiff, const TiffInput& input, const fs::path& path,
                                    std::span<const std::byte> tag, const OpenOptions& options) {
  const std::string& name = input.name;
  auto lsm = parse_lsm_info(tag);
  if (!lsm) return file_error(name, lsm.error().code, lsm.error().message);
  auto type = page_type(tiff.file, tiff.first);
  if (!type) return type.error();
  auto pages = image_pages(tiff);  // thumbnails carry NewSubfileType 1
  if (!pages) return pages.error();
  const long long Z = lsm->dim_z, C = lsm->channels, T = lsm->dim_time;
  if (lsm->dim_x != static_cast<std::int32_t>(tiff.first.width) ||
      lsm->dim_y != static_cast<std::int32_t>(tiff.first.height)) {
    return file_error(name, core::ErrorCode::kCorruptData, "CZ_LSMINFO size differs from the image pages");
  }
  if (tiff.first.samples != C) {
    return file_error(name, core::ErrorCode::kCorruptData,
                      "CZ_LSMINFO declares " + std::to_string(C) + " channels but pages hold " +
                          std::to_string(tiff.first.samples) + " samples");
  }
  auto counts = check_counts(name, lsm->dim_x, lsm->dim_y, Z, C, T, options, type.value());
  if (!counts) return counts.error();
  if (static_cast<long long>(pages->size()) < Z * T) {
    return file_error(name, core::ErrorCode::kCorruptData,
                      "CZ_LSMINFO declares " + std::to_string(Z * T) + " planes but the file holds " +
                          std::to_string(pages->size()) + " image pages (truncated?)");
  }
  core::DatasetInfo info = base_info(name, "lsm", tiff.first, type.value());
  info.dims.z = static_cast<int>(Z);
  info.channel_count = static_cast<int>(C);
  info.timepoint_count = static_cast<int>(T);
  if (std::isfinite(lsm->time_interval_s) && lsm->time_interval_s > 0.0) info.time_interval_s = lsm->time_interval_s;
  info.channels.resize(static_cast<std::size_t>(C));
  std::vector<std::optional<glm::vec3>> colors(static_cast<std::size_t>(C));
  if (lsm->channel_colors_offset != 0) {
    std::ifstream stream(path, std::ios::binary);
    stream.seekg(lsm->channel_colors_offset);
    std::vector<std::byte> block(64 * 1024);
    stream.read(reinterpret_cast<char*>(block.data()), static_cast<std::streamsize>(block.size()));
    block.resize(static_cast<std::size_t>(std::max<std::streamsize>(stream.gcount(), 0)));
    const LsmChannelBlock parsed = parse_lsm_channel_block(block);
    for (std::size_t i = 0; i < info.channels.size(); ++i) {
      if (i < parsed.names.size()) info.channels[i].name = parsed.names[i];
      if (i < parsed.colors.size() && parsed.colors[i] != glm::vec3(0.0f)) colors[i] = parsed.colors[i];
    }
  }
  const auto um = [](double m) { return plausible_voxel_um(m * 1e6) ? std::optional<double>(m * 1e6) : std::nullopt; };
  set_voxel_size(info, um(lsm->voxel_x_m), um(lsm->voxel_y_m), um(lsm->voxel_z_m));
  finish_channels(info, colors);
  TiffLayout layout;
  layout.files.push_back(input);
  for (long long t = 0; t < T; ++t) {
    for (long long c = 0; c < C; ++c) {
      for (long long z = 0; z < Z; ++z) {
        layout.planes.push_back({0, (*pages)[static_cast<std::size_t>(t * Z + z)], -1, static_cast<int>(c)});
      }
    }
  }
  return finish(std::move(info), std::move(layout), options, lsm->data_type == 2 ? std::optional<int>(12) : std::nullopt);
}

}  // namespace

core::Result<ReaderOutput> read_tiff_family(const fs::path& path, const OpenOptions& options) {
  TiffInput input{path, {}, path.filename().string()};
  auto tiff = open_tiff(input, options.max_volume_bytes);
  if (!tiff) return tiff.error();
  if (auto tag = tiff->file.tag_bytes(kLsmInfoTag)) {
    std::vector<std::byte> copy(tag->begin(), tag->end());  // the span dies with the next directory change
    return read_lsm(tiff.value(), input, path, copy, options);
  }
  const std::string& description = tiff->first.description;
  if (looks_like_ome_xml(description)) return read_ome(tiff.value(), input, path, options);
  if (auto ij = parse_imagej_description(description)) return read_imagej(tiff.value(), input, *ij, options);
  return read_plain(tiff.value(), input, options);
}

}  // namespace fluocast::io
