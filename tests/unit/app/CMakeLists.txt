fluocast_add_gtest(NAME app_tests LABELS unit
  SOURCES serve_options_test.cpp
  LIBS fluocast::app)

# The batch commands (segment, brainbow, track) run as the real binary on generated TIFFs.
find_package(TIFF REQUIRED)
fluocast_add_gtest(NAME app_batch_tests LABELS integration TIMEOUT 300
  SOURCES batch_commands_test.cpp
  LIBS fluocast::io TIFF::TIFF)
target_compile_definitions(app_batch_tests PRIVATE FLUOCAST_BINARY="$<TARGET_FILE:fluocast>"
  FLUOCAST_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(app_batch_tests fluocast)
