#pragma once
// What the batch commands (segment, brainbow, track) share: finding --help, loading one channel of
// one timepoint, a headless GL context with its shader library, and atomic text output.
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "app/commands.hpp"
#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/volume.hpp"
#include "gpu/egl_context.hpp"
#include "gpu/shader_library.hpp"

namespace fluocast::app {

// True when --help or -h appears anywhere among the arguments.
bool wants_help(Args args);

// Opens `path` and returns channel `channel` of timepoint `timepoint`, with range checks that name
// what the dataset has.
struct LoadedChannel {
  std::shared_ptr<core::Dataset> dataset;
  std::shared_ptr<const core::Volume> volume;
};
core::Result<LoadedChannel> load_channel(const std::string& path, int channel, int timepoint);

// An offscreen GL 4.5 context current on the calling thread, and the shaders compiled in it.
// Member order matters: the programs are deleted before the context goes away.
struct HeadlessGl {
  std::unique_ptr<gpu::EglContext> context;
  std::unique_ptr<gpu::ShaderLibrary> shaders;
};
core::Result<HeadlessGl> create_headless_gl();

// Writes `text` to `path` atomically (temporary sibling, fsync, rename); messages name the file only.
core::Status write_text_file(const std::filesystem::path& path, std::string_view text);

}  // namespace fluocast::app
