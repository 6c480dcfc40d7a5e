# GPU paint selection vs its CPU twin on llvmpipe-sized volumes (label gl: needs EGL).
fluocast_add_gtest(NAME segment_gl_tests LABELS gl
  SOURCES segment_gl_test.cpp
  LIBS fluocast::segment fluocast::reference_segment fluocast::io
  TIMEOUT 600)
