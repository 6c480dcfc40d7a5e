fluocast_add_gtest(NAME app_tests LABELS unit
  SOURCES serve_options_test.cpp
  LIBS fluocast::app)
