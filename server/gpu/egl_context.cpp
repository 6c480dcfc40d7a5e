#include "gpu/egl_context.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <cstring>
#include <string_view>
#include <vector>

#include "gpu/gl.hpp"

namespace fluocast::gpu {

namespace {

thread_local bool t_gl_thread = false;

bool has_extension(const char* list, std::string_view name) {
  if (list == nullptr) return false;
  std::string_view all(list);
  std::size_t pos = 0;
  while (pos < all.size()) {
    const std::size_t end = std::min(all.find(' ', pos), all.size());
    if (all.substr(pos, end - pos) == name) return true;
    pos = end + 1;
  }
  return false;
}

std::string egl_error_string(const char* what) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%s failed (EGL error 0x%04x)", what, static_cast<unsigned>(eglGetError()));
  return buf;
}

// Display in a unique_ptr: terminated when the owner goes (STYLE.md "C handles in unique_ptr").
struct DisplayDeleter {
  void operator()(void* display) const {
    if (display != EGL_NO_DISPLAY) eglTerminate(static_cast<EGLDisplay>(display));
  }
};
using DisplayPtr = std::unique_ptr<void, DisplayDeleter>;

struct Candidate {
  DisplayPtr display;
  std::string platform;
  std::string egl_vendor;
};

// Initializes `display`; returns it owned, or null when EGL refuses it.
DisplayPtr initialize(EGLDisplay display) {
  if (display == EGL_NO_DISPLAY) return DisplayPtr(EGL_NO_DISPLAY);
  EGLint major = 0;
  EGLint minor = 0;
  if (eglInitialize(display, &major, &minor) != EGL_TRUE) return DisplayPtr(EGL_NO_DISPLAY);
  return DisplayPtr(display);
}

// An NVIDIA EGL device when present: the GPU path on render hosts.
core::Result<Candidate> open_nvidia_device(const char* client_ext) {
  if (!has_extension(client_ext, "EGL_EXT_device_enumeration") || !has_extension(client_ext, "EGL_EXT_platform_device")) {
    return core::make_error(core::ErrorCode::kUnsupported, "EGL device enumeration not available");
  }
  auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto query_device_string =
      reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
  auto get_platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!query_devices || !query_device_string || !get_platform_display) {
    return core::make_error(core::ErrorCode::kUnsupported, "EGL device functions missing");
  }
  EGLint count = 0;
  if (query_devices(0, nullptr, &count) != EGL_TRUE || count <= 0) {
    return core::make_error(core::ErrorCode::kUnsupported, "no EGL devices");
  }
  std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
  query_devices(count, devices.data(), &count);
  for (EGLint i = 0; i < count; ++i) {
    const char* dev_ext = query_device_string(devices[i], EGL_EXTENSIONS);
    // Mesa's software device is no better than surfaceless; only a real NVIDIA device wins here.
    if (has_extension(dev_ext, "EGL_MESA_device_software")) continue;
    DisplayPtr display = initialize(get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr));
    if (display.get() == EGL_NO_DISPLAY) continue;
    const char* vendor = eglQueryString(static_cast<EGLDisplay>(display.get()), EGL_VENDOR);
    if (vendor != nullptr && std::strstr(vendor, "NVIDIA") != nullptr) {
      return Candidate{std::move(display), "device", vendor};
    }
  }
  return core::make_error(core::ErrorCode::kUnsupported, "no NVIDIA EGL device");
}

core::Result<Candidate> open_surfaceless(const char* client_ext) {
  if (!has_extension(client_ext, "EGL_MESA_platform_surfaceless")) {
    return core::make_error(core::ErrorCode::kUnsupported, "EGL_MESA_platform_surfaceless not available");
  }
  auto get_platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!get_platform_display) return core::make_error(core::ErrorCode::kUnsupported, "eglGetPlatformDisplayEXT missing");
  DisplayPtr display = initialize(get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr));
  if (display.get() == EGL_NO_DISPLAY) return core::make_error(core::ErrorCode::kGpu, egl_error_string("eglInitialize(surfaceless)"));
  const char* vendor = eglQueryString(static_cast<EGLDisplay>(display.get()), EGL_VENDOR);
  return Candidate{std::move(display), "surfaceless", vendor ? vendor : ""};
}

}  // namespace

struct EglContext::Handles {
  DisplayPtr display{EGL_NO_DISPLAY};
  EGLContext context = EGL_NO_CONTEXT;
  ~Handles() {
    if (context != EGL_NO_CONTEXT) {
      auto dpy = static_cast<EGLDisplay>(display.get());
      eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      eglDestroyContext(dpy, context);
      t_gl_thread = false;
    }
    // display terminates after the context is gone (member destruction order).
    eglReleaseThread();
  }
};

EglContext::EglContext(std::unique_ptr<Handles> handles, ContextInfo info)
    : handles_(std::move(handles)), info_(std::move(info)) {}

EglContext::~EglContext() = default;

core::Result<std::unique_ptr<EglContext>> EglContext::create(const EglOptions& options) {
  std::string platform = options.platform;
  if (platform.empty()) {
    if (const char* env = std::getenv("FLUOCAST_EGL_PLATFORM")) platform = env;
  }
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (client_ext == nullptr) {
    return core::make_error(core::ErrorCode::kGpu, "EGL client extensions unavailable (EGL 1.5 / EXT_client_extensions needed)");
  }

  std::string tried;
  std::optional<Candidate> chosen;
  if (platform.empty() || platform == "device") {
    auto device = open_nvidia_device(client_ext);
    if (device) chosen = std::move(device.value());
    else tried += "device: " + device.error().message + "; ";
  }
  if (!chosen && (platform.empty() || platform == "surfaceless")) {
    auto surfaceless = open_surfaceless(client_ext);
    if (surfaceless) chosen = std::move(surfaceless.value());
    else tried += "surfaceless: " + surfaceless.error().message + "; ";
  }
  if (!chosen) return core::make_error(core::ErrorCode::kGpu, "no usable EGL platform (" + tried + ")");

  auto handles = std::make_unique<Handles>();
  handles->display = std::move(chosen->display);
  auto dpy = static_cast<EGLDisplay>(handles->display.get());

  const char* display_ext = eglQueryString(dpy, EGL_EXTENSIONS);
  if (!has_extension(display_ext, "EGL_KHR_surfaceless_context")) {
    return core::make_error(core::ErrorCode::kGpu, "EGL_KHR_surfaceless_context not supported by " + chosen->egl_vendor);
  }
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) return core::make_error(core::ErrorCode::kGpu, egl_error_string("eglBindAPI(OpenGL)"));

  EGLConfig config = nullptr;
  if (!has_extension(display_ext, "EGL_KHR_no_config_context")) {
    const EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, EGL_DONT_CARE, EGL_NONE};
    EGLint n = 0;
    if (eglChooseConfig(dpy, attribs, &config, 1, &n) != EGL_TRUE || n < 1) {
      return core::make_error(core::ErrorCode::kGpu, egl_error_string("eglChooseConfig"));
    }
  }
  const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 4,
                                    EGL_CONTEXT_MINOR_VERSION, 5,
                                    EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                    EGL_CONTEXT_OPENGL_DEBUG, options.debug_context ? EGL_TRUE : EGL_FALSE,
                                    EGL_NONE};
  handles->context = eglCreateContext(dpy, config, EGL_NO_CONTEXT, context_attribs);
  if (handles->context == EGL_NO_CONTEXT) {
    return core::make_error(core::ErrorCode::kGpu, egl_error_string("eglCreateContext(OpenGL 4.5 core)"));
  }
  if (eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, handles->context) != EGL_TRUE) {
    return core::make_error(core::ErrorCode::kGpu, egl_error_string("eglMakeCurrent"));
  }
  t_gl_thread = true;

  auto gl_string = [](GLenum name) {
    const auto* s = reinterpret_cast<const char*>(glGetString(name));
    return std::string(s ? s : "");
  };
  ContextInfo info{chosen->platform, gl_string(GL_VENDOR), gl_string(GL_RENDERER), gl_string(GL_VERSION), chosen->egl_vendor};
  return std::unique_ptr<EglContext>(new EglContext(std::move(handles), std::move(info)));
}

core::Status EglContext::make_current() {
  auto dpy = static_cast<EGLDisplay>(handles_->display.get());
  if (eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, handles_->context) != EGL_TRUE) {
    return core::make_error(core::ErrorCode::kGpu, egl_error_string("eglMakeCurrent"));
  }
  t_gl_thread = true;
  return {};
}

bool is_gl_thread() { return t_gl_thread; }

}  // namespace fluocast::gpu
