#pragma once
// An EGL display + OpenGL 4.5 core context with no surface, current on the creating thread.
// Platform choice: an NVIDIA EGL device (EGL_EXT_platform_device) when one is enumerated, else
// Mesa's surfaceless platform (llvmpipe or a DRM driver), so the same code runs with and without a GPU.
#include <memory>
#include <string>

#include "core/result.hpp"

namespace fluocast::gpu {

struct EglOptions {
  bool debug_context = false;  // KHR_debug messages (slower; tests turn it on)
  // "" = automatic; "device" or "surfaceless" forces a platform (FLUOCAST_EGL_PLATFORM env var too).
  std::string platform;
};

struct ContextInfo {
  std::string platform;  // "device" or "surfaceless"
  std::string vendor;    // GL_VENDOR
  std::string renderer;  // GL_RENDERER
  std::string version;   // GL_VERSION
  std::string egl_vendor;
};

class EglContext {
 public:
  static core::Result<std::unique_ptr<EglContext>> create(const EglOptions& options = {});
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  const ContextInfo& info() const { return info_; }
  // Makes the context current on the calling thread (it is current on the creator after create()).
  core::Status make_current();

 private:
  struct Handles;
  explicit EglContext(std::unique_ptr<Handles> handles, ContextInfo info);
  std::unique_ptr<Handles> handles_;
  ContextInfo info_;
};

// True on the thread whose context is current (debug checks of the one-GL-thread rule).
bool is_gl_thread();

}  // namespace fluocast::gpu
