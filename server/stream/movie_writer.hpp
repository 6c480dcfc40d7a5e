#pragma once
// Movie export files: an MP4 through an `ffmpeg` child process (raw RGBA frames on its stdin),
// or, without ffmpeg, a zip of PNG frames (frame_00000.png ...) plus movie.txt (fps, size,
// frame count). Frames arrive one at a time; nothing holds more than one frame.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "core/result.hpp"
#include "stream/image_view.hpp"

namespace fluocast::stream {

struct MovieSpec {
  int width = 0;
  int height = 0;
  double fps = 25.0;
  int frames = 0;  // expected frame count (the zip's manifest; ffmpeg does not need it)
};

class MovieWriter {
 public:
  virtual ~MovieWriter() = default;  // an unfinished movie is abandoned (child killed, file left to the caller)
  virtual core::Status add_frame(const ImageView& frame) = 0;
  virtual core::Status finish() = 0;
  virtual std::string_view extension() const = 0;  // "mp4" or "zip"
  virtual std::string_view content_type() const = 0;
};

core::Result<std::unique_ptr<MovieWriter>> open_zip_movie(const std::filesystem::path& path, const MovieSpec& spec);
core::Result<std::unique_ptr<MovieWriter>> open_ffmpeg_movie(const std::filesystem::path& ffmpeg,
                                                             const std::filesystem::path& path, const MovieSpec& spec);

// The first executable `name` on $PATH, if any.
std::optional<std::filesystem::path> find_executable(std::string_view name);

}  // namespace fluocast::stream
