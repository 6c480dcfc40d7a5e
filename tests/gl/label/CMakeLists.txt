# GPU label jobs (Brainbow, connected components) against the CPU engine and twins on small
# volumes (label gl: needs EGL; llvmpipe is enough).
fluocast_add_gtest(NAME label_gl_tests LABELS gl
  SOURCES label_gl_test.cpp
  LIBS fluocast::label fluocast::label_reference
  TIMEOUT 600)
# Labels in the live ray caster (LABELS variant) against label::colorize().
fluocast_add_gtest(NAME label_render_gl_tests LABELS gl
  SOURCES label_render_gl_test.cpp
  LIBS fluocast::label fluocast::render fluocast::gpu
  TIMEOUT 120)
# Labels on bricked volumes (issue #9 point 5): bricked labelled frames vs whole ones, budgets,
# the live Brainbow job on a bricked channel and its refusal over the budget.
fluocast_add_gtest(NAME label_bricked_gl_tests LABELS gl
  SOURCES bricked_labels_gl_test.cpp
  LIBS fluocast::label fluocast::label_reference fluocast::render fluocast::reference_render
  TIMEOUT 300)
