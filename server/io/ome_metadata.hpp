#pragma once
// OME-XML as stored in an OME-TIFF's first ImageDescription: every Image's Pixels (sizes,
// DimensionOrder, type, physical sizes in µm), channels and TiffData plane mapping.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.hpp"

namespace fluocast::io {

struct OmeChannel {
  std::string name;
  std::optional<double> excitation_nm;
  std::optional<double> emission_nm;
  std::optional<std::uint32_t> rgba;  // OME's signed RGBA, as stored (-1 = white = unset)
  int samples_per_pixel = 1;
};

// One TiffData block: `plane_count` planes starting at (first_z, first_c, first_t) in the
// Image's DimensionOrder live in consecutive IFDs from `ifd` of `file_name` (empty: this file).
struct OmeTiffData {
  int ifd = 0;
  int first_z = 0, first_c = 0, first_t = 0;
  std::optional<int> plane_count;  // unset: 1 when IFD was given, else all remaining planes
  bool ifd_given = false;
  std::string file_name;
};

struct OmeImage {
  std::string name;
  std::string dimension_order = "XYZCT";
  std::string pixel_type;
  long long size_x = 0, size_y = 0, size_z = 1, size_c = 1, size_time = 1;
  std::optional<double> physical_x_um, physical_y_um, physical_z_um;
  std::optional<double> time_increment_s;
  std::vector<OmeChannel> channels;
  std::vector<OmeTiffData> tiff_data;
};

struct OmeMetadata {
  std::vector<OmeImage> images;
};

// Parses and checks the XML (sizes positive, DimensionOrder a permutation of XYZCT, units
// known). Errors describe the problem without echoing the document.
core::Result<OmeMetadata> parse_ome_xml(std::string_view xml);

// True when an ImageDescription holds OME-XML.
bool looks_like_ome_xml(std::string_view description);

}  // namespace fluocast::io
