# GL tests of the render module (need EGL: llvmpipe without a GPU). Small sizes: llvmpipe is slow.
fluocast_add_gtest(NAME render_gl_tests LABELS gl
  SOURCES render_thread_gl_test.cpp raycast_accuracy_gl_test.cpp
  LIBS fluocast::render fluocast::gpu fluocast::reference_render
  TIMEOUT 300)
