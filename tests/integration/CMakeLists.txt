# Integration tests (label `integration`): the real build/bin/fluocast on 127.0.0.1, port 0,
# driven by Beast clients. A reduced demo keeps llvmpipe frames fast.
add_subdirectory(support)

find_package(PkgConfig REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(Boost 1.81 REQUIRED CONFIG)
pkg_check_modules(TURBOJPEG_INTEGRATION REQUIRED IMPORTED_TARGET libturbojpeg)

fluocast_add_gtest(NAME integration_tests LABELS integration TIMEOUT 300
  SOURCES streaming_test.cpp persistence_test.cpp isolation_test.cpp time_series_test.cpp sessions_test.cpp tls_test.cpp selection_test.cpp
    loading_test.cpp large_data_test.cpp streamed_channels_test.cpp derived_series_test.cpp
  LIBS fluocast_test_net_support fluocast::core fluocast::io fluocast::protocol PkgConfig::TURBOJPEG_INTEGRATION
    OpenSSL::SSL OpenSSL::Crypto Boost::headers ZLIB::ZLIB PNG::PNG)
target_compile_definitions(integration_tests PRIVATE FLUOCAST_BINARY="$<TARGET_FILE:fluocast>"
  FLUOCAST_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(integration_tests fluocast)

# Issue #8 over the WebSocket: live Brainbow, components, highlight, CSV, cancel, tracking.
fluocast_add_gtest(NAME label_integration_tests LABELS integration TIMEOUT 600
  SOURCES label_test.cpp streamed_tracking_test.cpp
  LIBS fluocast_test_net_support fluocast::core fluocast::protocol fluocast::io fluocast::label_reference PNG::PNG
    PkgConfig::TURBOJPEG_INTEGRATION)
target_compile_definitions(label_integration_tests PRIVATE FLUOCAST_BINARY="$<TARGET_FILE:fluocast>"
  FLUOCAST_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(label_integration_tests fluocast)
# Web workbench (issue #7): stills, movies, cancel, histograms and the probe through the binary.
fluocast_add_gtest(NAME workbench_integration_tests LABELS integration TIMEOUT 300
  SOURCES workbench_test.cpp workbench_views_test.cpp
  LIBS fluocast_test_net_support fluocast::core fluocast::protocol PNG::PNG PkgConfig::TURBOJPEG_INTEGRATION)
target_compile_definitions(workbench_integration_tests PRIVATE FLUOCAST_BINARY="$<TARGET_FILE:fluocast>")
add_dependencies(workbench_integration_tests fluocast)
