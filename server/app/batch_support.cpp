#include "app/batch_support.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "io/open_dataset.hpp"

namespace fluocast::app {

namespace fs = std::filesystem;

bool wants_help(Args args) {
  for (std::string_view a : args) {
    if (a == "--help" || a == "-h") return true;
  }
  return false;
}

core::Result<LoadedChannel> load_channel(const std::string& path, int channel, int timepoint) {
  auto dataset = io::open_dataset(path);
  if (!dataset) return dataset.error();
  const core::DatasetInfo& info = (*dataset)->info();
  if (channel < 0 || channel >= info.channel_count) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "channel " + std::to_string(channel) +
                                                                   " does not exist (the dataset has " +
                                                                   std::to_string(info.channel_count) + ")");
  }
  if (timepoint < 0 || timepoint >= info.timepoint_count) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "timepoint " + std::to_string(timepoint) +
                                                                   " does not exist (the dataset has " +
                                                                   std::to_string(info.timepoint_count) + ")");
  }
  auto tp = (*dataset)->timepoint(timepoint);
  if (!tp) return tp.error();
  const auto& channels = (*tp)->channels;
  if (static_cast<std::size_t>(channel) >= channels.size() || !channels[static_cast<std::size_t>(channel)]) {
    return core::make_error(core::ErrorCode::kCorruptData,
                            "timepoint " + std::to_string(timepoint) + " lacks channel " + std::to_string(channel));
  }
  LoadedChannel loaded;
  loaded.volume = channels[static_cast<std::size_t>(channel)];
  loaded.dataset = std::move(dataset).value();
  return loaded;
}

core::Result<HeadlessGl> create_headless_gl() {
  auto context = gpu::EglContext::create();
  if (!context) {
    return core::make_error(context.error().code, "no offscreen OpenGL 4.5 context: " + context.error().message);
  }
  HeadlessGl gl;
  gl.context = std::move(context).value();
  gl.shaders = std::make_unique<gpu::ShaderLibrary>();
  return gl;
}

core::Status write_text_file(const fs::path& path, std::string_view text) {
  const std::string name = path.filename().string();
  const auto fail = [&](const std::string& what) {
    return core::make_error(core::ErrorCode::kIo, "cannot write " + name + ": " + what);
  };
  if (name.empty()) return core::make_error(core::ErrorCode::kInvalidArgument, "the output path must name a file");
  std::error_code ec;
  if (fs::is_directory(path, ec)) return fail("a folder of that name exists");
  static std::atomic<unsigned> counter{0};
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const fs::path temp =
      folder / ("." + name + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1)));
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) return fail("its folder does not exist");
    return fail(std::string("cannot create it (") + std::strerror(e) + ")");
  }
  std::size_t written = 0;
  int error = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      error = errno;
      break;
    }
    written += static_cast<std::size_t>(n);
  }
  if (error == 0 && ::fsync(fd) != 0) error = errno;
  if (::close(fd) != 0 && error == 0) error = errno;
  if (error == 0 && ::rename(temp.c_str(), path.c_str()) != 0) error = errno;
  if (error != 0) {
    ::unlink(temp.c_str());
    return fail(std::strerror(error));
  }
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);  // best effort: the data itself is already durable under its final name's inode
    ::close(dir);
  }
  return {};
}

}  // namespace fluocast::app
