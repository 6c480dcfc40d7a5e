#pragma once
// ImageJ's ImageDescription ("ImageJ=1.54f\nimages=90\nchannels=2\nslices=45\n..."): the
// hyperstack shape (planes ordered channel fastest, then slice, then frame) and calibration.
#include <optional>
#include <string>
#include <string_view>

namespace fluocast::io {

struct ImageJMetadata {
  int images = 1;
  int channels = 1;
  int slices = 1;
  int frames = 1;
  std::optional<double> spacing;    // z step in `unit`
  std::string unit;                 // unescaped: "\u00B5m" becomes "µm"
  std::optional<double> frame_interval_s;
};

// nullopt when the text is not an ImageJ description. Shape keys that are missing follow
// ImageJ's rules (images only: a plain stack of slices). Counts are not validated here.
std::optional<ImageJMetadata> parse_imagej_description(std::string_view text);

// Replaces \uXXXX escapes (as ImageJ writes non-ASCII units) by UTF-8.
std::string unescape_java_unicode(std::string_view text);

}  // namespace fluocast::io
