find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG_SESSION_TEST REQUIRED IMPORTED_TARGET libturbojpeg)
fluocast_add_gtest(NAME session_tests LABELS unit
  SOURCES session_test.cpp protocol_round_trip_test.cpp session_store_test.cpp render_messages_test.cpp dataset_catalog_test.cpp session_control_test.cpp selection_codec_test.cpp
  LIBS fluocast::session PkgConfig::TURBOJPEG_SESSION_TEST)
target_include_directories(session_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Issue #8: protocol <-> label translation (presets, bad parameters, pages, tracks, CSV).
fluocast_add_gtest(NAME label_session_tests LABELS unit
  SOURCES label_codec_test.cpp
  LIBS fluocast::session fluocast::label)
