#pragma once
// Move-only owners of GL names (STYLE.md "GL names have exactly one owner"): an empty state that
// needs no context, copy deleted, the destructor deletes. Every kind counts its live objects so
// tests can assert that teardown leaked nothing. Only the GL thread creates or destroys them.
#include <array>
#include <atomic>
#include <cstdint>
#include <utility>

#include "gpu/gl.hpp"

namespace fluocast::gpu {

enum class GlKind : std::uint8_t { kTexture, kBuffer, kFramebuffer, kProgram, kShader, kVertexArray, kQuery, kFence, kSampler, kCount };

const char* gl_kind_name(GlKind kind);
// Live objects of one kind, and of all kinds together.
long live_gl_objects(GlKind kind);
long live_gl_objects();

namespace detail {
void count_created(GlKind kind);
void count_destroyed(GlKind kind);
void check_gl_thread();
}  // namespace detail

// One wrapper template; Traits supplies kind, create and destroy (below).
template <typename Traits>
class GlObject {
 public:
  GlObject() = default;
  // Takes ownership of an existing name (0 = empty).
  explicit GlObject(GLuint id) : id_(id) {
    if (id_ != 0) detail::count_created(Traits::kKind);
  }
  template <typename... A>
  static GlObject create(A... args) {
    detail::check_gl_thread();
    return GlObject(Traits::create(args...));
  }
  ~GlObject() { reset(); }
  GlObject(const GlObject&) = delete;
  GlObject& operator=(const GlObject&) = delete;
  GlObject(GlObject&& other) noexcept : id_(std::exchange(other.id_, 0)) {}
  GlObject& operator=(GlObject&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, 0);
    }
    return *this;
  }

  GLuint id() const { return id_; }
  explicit operator bool() const { return id_ != 0; }
  void reset() {
    if (id_ == 0) return;
    detail::check_gl_thread();
    Traits::destroy(id_);
    detail::count_destroyed(Traits::kKind);
    id_ = 0;
  }

 private:
  GLuint id_ = 0;
};

struct TextureTraits {
  static constexpr GlKind kKind = GlKind::kTexture;
  static GLuint create(GLenum target) { GLuint id = 0; glCreateTextures(target, 1, &id); return id; }
  static void destroy(GLuint id) { glDeleteTextures(1, &id); }
};
struct BufferTraits {
  static constexpr GlKind kKind = GlKind::kBuffer;
  static GLuint create() { GLuint id = 0; glCreateBuffers(1, &id); return id; }
  static void destroy(GLuint id) { glDeleteBuffers(1, &id); }
};
struct FramebufferTraits {
  static constexpr GlKind kKind = GlKind::kFramebuffer;
  static GLuint create() { GLuint id = 0; glCreateFramebuffers(1, &id); return id; }
  static void destroy(GLuint id) { glDeleteFramebuffers(1, &id); }
};
struct ProgramTraits {
  static constexpr GlKind kKind = GlKind::kProgram;
  static GLuint create() { return glCreateProgram(); }
  static void destroy(GLuint id) { glDeleteProgram(id); }
};
struct ShaderTraits {
  static constexpr GlKind kKind = GlKind::kShader;
  static GLuint create(GLenum stage) { return glCreateShader(stage); }
  static void destroy(GLuint id) { glDeleteShader(id); }
};
struct VertexArrayTraits {
  static constexpr GlKind kKind = GlKind::kVertexArray;
  static GLuint create() { GLuint id = 0; glCreateVertexArrays(1, &id); return id; }
  static void destroy(GLuint id) { glDeleteVertexArrays(1, &id); }
};
struct QueryTraits {
  static constexpr GlKind kKind = GlKind::kQuery;
  static GLuint create(GLenum target) { GLuint id = 0; glCreateQueries(target, 1, &id); return id; }
  static void destroy(GLuint id) { glDeleteQueries(1, &id); }
};
struct SamplerTraits {
  static constexpr GlKind kKind = GlKind::kSampler;
  static GLuint create() { GLuint id = 0; glCreateSamplers(1, &id); return id; }
  static void destroy(GLuint id) { glDeleteSamplers(1, &id); }
};

using Texture = GlObject<TextureTraits>;
using Buffer = GlObject<BufferTraits>;
using Framebuffer = GlObject<FramebufferTraits>;
using Program = GlObject<ProgramTraits>;
using Shader = GlObject<ShaderTraits>;
using VertexArray = GlObject<VertexArrayTraits>;
using Query = GlObject<QueryTraits>;
using Sampler = GlObject<SamplerTraits>;

// A fence sync object (GLsync is a pointer, not a GLuint name).
class Fence {
 public:
  Fence() = default;
  static Fence insert();  // glFenceSync after the commands issued so far
  ~Fence() { reset(); }
  Fence(const Fence&) = delete;
  Fence& operator=(const Fence&) = delete;
  Fence(Fence&& other) noexcept : sync_(std::exchange(other.sync_, nullptr)) {}
  Fence& operator=(Fence&& other) noexcept {
    if (this != &other) {
      reset();
      sync_ = std::exchange(other.sync_, nullptr);
    }
    return *this;
  }
  explicit operator bool() const { return sync_ != nullptr; }
  // True once the GPU passed the fence; waits at most timeout_ns (0 = poll). Flushes on first wait.
  bool wait(std::uint64_t timeout_ns);
  void reset();

 private:
  GLsync sync_ = nullptr;
};

// Drains glGetError; returns the first error (0 when none). Tests assert zero after each frame.
GLenum take_gl_error();

}  // namespace fluocast::gpu
