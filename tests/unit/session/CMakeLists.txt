find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG_SESSION_TEST REQUIRED IMPORTED_TARGET libturbojpeg)
fluocast_add_gtest(NAME session_tests LABELS unit
  SOURCES session_test.cpp protocol_round_trip_test.cpp session_store_test.cpp render_messages_test.cpp dataset_catalog_test.cpp session_control_test.cpp selection_codec_test.cpp derived_channel_job_test.cpp
    derived_series_test.cpp
  LIBS fluocast::session PkgConfig::TURBOJPEG_SESSION_TEST)
target_include_directories(session_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Issue #8: protocol <-> label translation (presets, bad parameters, pages, tracks, CSV).
fluocast_add_gtest(NAME label_session_tests LABELS unit
  SOURCES label_codec_test.cpp
  LIBS fluocast::session fluocast::label)

# Web workbench (issue #7): histograms, probe vs the ray caster's CPU twin, zip/PNG/movie files,
# downloads, jobs, and the workbench messages through a session.
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
fluocast_add_gtest(NAME workbench_tests LABELS unit
  SOURCES ${PROJECT_SOURCE_DIR}/tests/unit/workbench/histogram_probe_test.cpp
    ${PROJECT_SOURCE_DIR}/tests/unit/workbench/files_test.cpp
    ${PROJECT_SOURCE_DIR}/tests/unit/workbench/session_workbench_test.cpp
  LIBS fluocast::session fluocast::reference_render PNG::PNG ZLIB::ZLIB)
target_include_directories(workbench_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
