find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG_TEST REQUIRED IMPORTED_TARGET libturbojpeg)
fluocast_add_gtest(NAME stream_tests LABELS unit
  SOURCES jpeg_encoder_test.cpp encoder_pool_test.cpp frame_deduplicator_test.cpp quality_controller_test.cpp
  LIBS fluocast::stream PkgConfig::TURBOJPEG_TEST)
