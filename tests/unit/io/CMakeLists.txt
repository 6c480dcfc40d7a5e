find_package(TIFF REQUIRED)
find_package(ZLIB REQUIRED)
fluocast_add_gtest(NAME io_tests LABELS unit
  SOURCES tiff_readers_test.cpp formats_test.cpp store_test.cpp real_files_test.cpp data_roots_test.cpp
    tiff_writer_test.cpp streamed_formats_test.cpp
  LIBS fluocast::io TIFF::TIFF ZLIB::ZLIB)
# Real files live in shared/ beside the repository (FLUOCAST_REAL_DATA overrides); absent -> skipped.
target_compile_definitions(io_tests PRIVATE FLUOCAST_REAL_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real")

# OME-Zarr: fixtures are written at test time with the same Debian codecs the reader uses.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZARR_CODECS REQUIRED IMPORTED_TARGET blosc libzstd)
fluocast_add_gtest(NAME io_zarr_tests LABELS unit
  SOURCES zarr_test.cpp
  LIBS fluocast::io PkgConfig::ZARR_CODECS ZLIB::ZLIB TIFF::TIFF)

# The info command is compiled into its test directly (the app module links it into the binary).
fluocast_add_gtest(NAME io_info_tests LABELS unit
  SOURCES info_command_test.cpp ${PROJECT_SOURCE_DIR}/server/app/info_command.cpp
  LIBS fluocast::io TIFF::TIFF PkgConfig::ZARR_CODECS ZLIB::ZLIB)

# Loading progress and cancel through every reader (issue #7).
fluocast_add_gtest(NAME io_progress_tests LABELS unit
  SOURCES read_progress_test.cpp
  LIBS fluocast::io TIFF::TIFF PkgConfig::ZARR_CODECS ZLIB::ZLIB)
