# GPU paint selection vs its CPU twin on llvmpipe-sized volumes (label gl: needs EGL).
fluocast_add_gtest(NAME segment_gl_tests LABELS gl
  SOURCES segment_gl_test.cpp
  LIBS fluocast::segment fluocast::reference_segment fluocast::io
  TIMEOUT 600)
# The tone-mapping weight map of live strokes on a render thread vs its twin (SPEC §6).
fluocast_add_gtest(NAME segment_weight_map_gl_tests LABELS gl
  SOURCES weight_map_gl_test.cpp
  LIBS fluocast::segment fluocast::reference_segment fluocast::render
  TIMEOUT 300)

# Paint selection on bricked volumes through the render thread (issue #9 point 5).
fluocast_add_gtest(NAME segment_bricked_gl_tests LABELS gl
  SOURCES bricked_selection_gl_test.cpp streamed_selection_gl_test.cpp
  LIBS fluocast::segment fluocast::reference_segment fluocast::render fluocast::reference_render fluocast::io
  TIMEOUT 300)
