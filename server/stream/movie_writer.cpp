#include "stream/movie_writer.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "io/zip_writer.hpp"
#include "stream/png_encoder.hpp"

extern char** environ;

namespace fluocast::stream {

namespace {

core::Error io_error(std::string message) { return core::make_error(core::ErrorCode::kIo, std::move(message)); }

core::Status check_frame(const ImageView& frame, const MovieSpec& spec) {
  if (frame.width != spec.width || frame.height != spec.height || frame.rgba.size() != frame.expected_bytes()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "movie frame does not match the movie size");
  }
  return {};
}

class ZipMovie final : public MovieWriter {
 public:
  ZipMovie(io::ZipWriter zip, MovieSpec spec) : zip_(std::move(zip)), spec_(spec) {}

  core::Status add_frame(const ImageView& frame) override {
    if (auto s = check_frame(frame, spec_); !s) return s;
    auto png = encode_png(frame);
    if (!png) return png.error();
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", frames_);
    // PNG is already deflated: store it (deflating again costs time and gains nothing).
    auto s = zip_.add(name, {reinterpret_cast<const std::uint8_t*>(png->data()), png->size()}, io::ZipMethod::kStored);
    if (s) ++frames_;
    return s;
  }

  core::Status finish() override {
    char manifest[160];
    const int n = std::snprintf(manifest, sizeof manifest, "fluocast movie\nframes %d\nfps %g\nwidth %d\nheight %d\n",
                                frames_, spec_.fps, spec_.width, spec_.height);
    if (auto s = zip_.add("movie.txt", {reinterpret_cast<const std::uint8_t*>(manifest), static_cast<std::size_t>(n)},
                          io::ZipMethod::kDeflate);
        !s) {
      return s;
    }
    return zip_.finish();
  }

  std::string_view extension() const override { return "zip"; }
  std::string_view content_type() const override { return "application/zip"; }

 private:
  io::ZipWriter zip_;
  MovieSpec spec_;
  int frames_ = 0;
};

// Writes to a pipe without the process-wide SIGPIPE default (termination): the signal is blocked
// on this thread for the write and a pending one is consumed, so a dead ffmpeg is an error value.
bool write_all(int fd, const std::uint8_t* data, std::size_t size) {
  sigset_t pipe_set;
  sigset_t previous;
  sigemptyset(&pipe_set);
  sigaddset(&pipe_set, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &pipe_set, &previous);
  bool ok = true;
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ok = false;
      break;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  if (!ok && errno == EPIPE) {
    const timespec zero{0, 0};
    sigtimedwait(&pipe_set, nullptr, &zero);
  }
  pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  return ok;
}

class FfmpegMovie final : public MovieWriter {
 public:
  FfmpegMovie(pid_t child, int input, MovieSpec spec) : child_(child), input_(input), spec_(spec) {}
  ~FfmpegMovie() override {
    if (input_ >= 0) ::close(input_);
    if (child_ > 0) {
      ::kill(child_, SIGKILL);
      int status = 0;
      while (::waitpid(child_, &status, 0) < 0 && errno == EINTR) {
      }
    }
  }

  core::Status add_frame(const ImageView& frame) override {
    if (auto s = check_frame(frame, spec_); !s) return s;
    if (input_ < 0) return io_error("the video encoder has stopped");
    const std::size_t row_bytes = static_cast<std::size_t>(frame.width) * 4;
    // Raw RGBA rows top-down (ffmpeg's order); GL images are flipped row by row.
    for (int y = 0; y < frame.height; ++y) {
      const int src = frame.bottom_up ? frame.height - 1 - y : y;
      const std::uint8_t* row = frame.rgba.data() + static_cast<std::size_t>(src) * row_bytes;
      if (!write_all(input_, row, row_bytes)) return io_error("the video encoder (ffmpeg) stopped accepting frames");
    }
    return {};
  }

  core::Status finish() override {
    if (input_ >= 0) ::close(input_);
    input_ = -1;
    int status = 0;
    pid_t r;
    do {
      r = ::waitpid(child_, &status, 0);
    } while (r < 0 && errno == EINTR);
    child_ = -1;
    if (r < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) return io_error("the video encoder (ffmpeg) failed");
    return {};
  }

  std::string_view extension() const override { return "mp4"; }
  std::string_view content_type() const override { return "video/mp4"; }

 private:
  pid_t child_ = -1;
  int input_ = -1;
  MovieSpec spec_;
};

core::Status check_spec(const MovieSpec& spec) {
  if (spec.width <= 0 || spec.height <= 0 || spec.width > 16384 || spec.height > 16384) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "movie size out of range");
  }
  if (!(spec.fps > 0.0 && spec.fps <= 1000.0)) return core::make_error(core::ErrorCode::kInvalidArgument, "movie fps out of range");
  return {};
}

}  // namespace

core::Result<std::unique_ptr<MovieWriter>> open_zip_movie(const std::filesystem::path& path, const MovieSpec& spec) {
  if (auto s = check_spec(spec); !s) return s.error();
  auto zip = io::ZipWriter::create(path);
  if (!zip) return zip.error();
  return std::unique_ptr<MovieWriter>(std::make_unique<ZipMovie>(std::move(*zip), spec));
}

core::Result<std::unique_ptr<MovieWriter>> open_ffmpeg_movie(const std::filesystem::path& ffmpeg,
                                                             const std::filesystem::path& path, const MovieSpec& spec) {
  if (auto s = check_spec(spec); !s) return s.error();
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return io_error("cannot create a pipe for the video encoder");
  const std::string size = std::to_string(spec.width) + "x" + std::to_string(spec.height);
  char fps[32];
  std::snprintf(fps, sizeof fps, "%g", spec.fps);
  // yuv420p (what players expect) needs even sizes: pad by one pixel where needed.
  std::vector<std::string> args = {ffmpeg.string(), "-hide_banner", "-loglevel", "error", "-nostdin", "-y",
                                   "-f", "rawvideo", "-pix_fmt", "rgba", "-s", size, "-framerate", fps,
                                   "-i", "pipe:0", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p",
                                   "-movflags", "+faststart", path.string()};
  // -nostdin only stops ffmpeg's interactive keys; the frames still come through pipe:0.
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[0], STDIN_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t child = -1;
  const int rc = posix_spawn(&child, ffmpeg.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[0]);
  if (rc != 0) {
    ::close(fds[1]);
    return io_error("cannot start the video encoder (ffmpeg)");
  }
  return std::unique_ptr<MovieWriter>(std::make_unique<FfmpegMovie>(child, fds[1], spec));
}

std::optional<std::filesystem::path> find_executable(std::string_view name) {
  const char* path = std::getenv("PATH");
  if (path == nullptr || name.empty() || name.find('/') != std::string_view::npos) return std::nullopt;
  std::string_view rest(path);
  while (!rest.empty()) {
    const std::size_t colon = rest.find(':');
    const std::string_view dir = rest.substr(0, colon);
    rest = colon == std::string_view::npos ? std::string_view{} : rest.substr(colon + 1);
    if (dir.empty()) continue;
    std::filesystem::path candidate = std::filesystem::path(dir) / name;
    if (::access(candidate.c_str(), X_OK) == 0 && std::filesystem::is_regular_file(candidate)) return candidate;
  }
  return std::nullopt;
}

}  // namespace fluocast::stream
