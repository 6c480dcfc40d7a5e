/* Loaded by vtk_compare.py (RTLD_GLOBAL, before VTK) so that VTK can render on an EGL surfaceless
 * context: Debian's GLEW is built for GLX, and its glewInit loads every GL entry point, then fails
 * with GLEW_ERROR_NO_GLX_DISPLAY (there is no X display). This glewInit calls the real one and
 * reports that one error as success; any other error passes through. Benchmark use only. */
#define _GNU_SOURCE
#include <dlfcn.h>

typedef unsigned int GLenum;

enum { kGlewOk = 0, kGlewErrorNoGlVersion = 1, kGlewErrorNoGlxDisplay = 4 };

GLenum glewInit(void) {
  void* glew = dlopen("libGLEW.so.2.2", RTLD_NOW | RTLD_NOLOAD);
  if (glew == 0) glew = dlopen("libGLEW.so.2.2", RTLD_NOW);
  GLenum (*real_init)(void) = glew ? (GLenum (*)(void))dlsym(glew, "glewInit") : 0;
  if (real_init == 0 || real_init == glewInit) return kGlewErrorNoGlVersion;
  const GLenum result = real_init();
  return result == kGlewErrorNoGlxDisplay ? kGlewOk : result;
}
