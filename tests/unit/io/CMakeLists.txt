find_package(TIFF REQUIRED)
find_package(ZLIB REQUIRED)
fluocast_add_gtest(NAME io_tests LABELS unit
  SOURCES tiff_readers_test.cpp formats_test.cpp
  LIBS fluocast::io TIFF::TIFF ZLIB::ZLIB)
