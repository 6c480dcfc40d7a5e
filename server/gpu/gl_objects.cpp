#include "gpu/gl_objects.hpp"

#include <cassert>

#include "gpu/egl_context.hpp"

namespace fluocast::gpu {

namespace {
std::array<std::atomic<long>, static_cast<std::size_t>(GlKind::kCount)> g_live{};
}

const char* gl_kind_name(GlKind kind) {
  switch (kind) {
    case GlKind::kTexture: return "texture";
    case GlKind::kBuffer: return "buffer";
    case GlKind::kFramebuffer: return "framebuffer";
    case GlKind::kProgram: return "program";
    case GlKind::kShader: return "shader";
    case GlKind::kVertexArray: return "vertex array";
    case GlKind::kQuery: return "query";
    case GlKind::kFence: return "fence";
    case GlKind::kSampler: return "sampler";
    case GlKind::kCount: break;
  }
  return "?";
}

long live_gl_objects(GlKind kind) { return g_live[static_cast<std::size_t>(kind)].load(); }
long live_gl_objects() {
  long total = 0;
  for (const auto& n : g_live) total += n.load();
  return total;
}

namespace detail {
void count_created(GlKind kind) { g_live[static_cast<std::size_t>(kind)].fetch_add(1); }
void count_destroyed(GlKind kind) { g_live[static_cast<std::size_t>(kind)].fetch_sub(1); }
void check_gl_thread() { assert(is_gl_thread() && "GL object touched off the GL thread"); }
}  // namespace detail

Fence Fence::insert() {
  detail::check_gl_thread();
  Fence f;
  f.sync_ = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
  if (f.sync_ != nullptr) detail::count_created(GlKind::kFence);
  return f;
}

bool Fence::wait(std::uint64_t timeout_ns) {
  if (sync_ == nullptr) return true;
  const GLenum r = glClientWaitSync(sync_, GL_SYNC_FLUSH_COMMANDS_BIT, timeout_ns);
  return r == GL_ALREADY_SIGNALED || r == GL_CONDITION_SATISFIED || r == GL_WAIT_FAILED;
}

void Fence::reset() {
  if (sync_ == nullptr) return;
  detail::check_gl_thread();
  glDeleteSync(sync_);
  detail::count_destroyed(GlKind::kFence);
  sync_ = nullptr;
}

GLenum take_gl_error() {
  GLenum first = GL_NO_ERROR;
  for (int i = 0; i < 32; ++i) {
    const GLenum e = glGetError();
    if (e == GL_NO_ERROR) break;
    if (first == GL_NO_ERROR) first = e;
  }
  return first;
}

}  // namespace fluocast::gpu
