# GL tests of the render module (need EGL: llvmpipe without a GPU). Small sizes: llvmpipe is slow.
fluocast_add_gtest(NAME render_gl_tests LABELS gl
  SOURCES render_thread_gl_test.cpp raycast_accuracy_gl_test.cpp stress_gl_test.cpp overlay_gl_test.cpp
          compute_gl_test.cpp passes_gl_test.cpp multiview_gl_test.cpp specialization_gl_test.cpp
  LIBS fluocast::render fluocast::gpu fluocast::reference_render
  TIMEOUT 300)

# Bricking, multiresolution and budgets (issue #9).
fluocast_add_gtest(NAME render_brick_gl_tests LABELS gl
  SOURCES brick_gl_test.cpp
  LIBS fluocast::render fluocast::gpu fluocast::reference_render
  TIMEOUT 300)

# `fluocast render` / `fluocast bench` end to end: the command sources are compiled in directly.
if(TARGET fluocast::io)
  find_package(PNG REQUIRED)
  fluocast_add_gtest(NAME render_command_gl_tests LABELS gl
    SOURCES commands_gl_test.cpp
            ${PROJECT_SOURCE_DIR}/server/app/render_command.cpp
            ${PROJECT_SOURCE_DIR}/server/app/bench_command.cpp
    LIBS fluocast::render fluocast::stream fluocast::io fluocast::session PNG::PNG
    TIMEOUT 300)
  target_include_directories(render_command_gl_tests PRIVATE ${PROJECT_SOURCE_DIR}/server)
endif()

# Out of core: an OME-Zarr series through the DatasetStore and a budgeted render thread (issue #9).
if(TARGET fluocast::io)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(LARGE_DATA_CODECS REQUIRED IMPORTED_TARGET blosc libzstd)
  find_package(ZLIB REQUIRED)
  find_package(TIFF REQUIRED)
  fluocast_add_gtest(NAME large_data_gl_tests LABELS gl
    SOURCES large_data_gl_test.cpp streamed_gl_test.cpp streamed_pyramid_gl_test.cpp
    LIBS fluocast::render fluocast::io fluocast::reference_render PkgConfig::LARGE_DATA_CODECS ZLIB::ZLIB TIFF::TIFF
    TIMEOUT 300)
  target_include_directories(large_data_gl_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/io)
endif()
# The value probe (CPU, render/probe.cpp) against GPU images (issue #7).
fluocast_add_gtest(NAME probe_gl_tests LABELS gl
  SOURCES probe_gl_test.cpp
  LIBS fluocast::render fluocast::gpu
  TIMEOUT 300)
