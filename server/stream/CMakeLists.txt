find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
find_package(PNG REQUIRED)

add_library(fluocast_stream
  encoder_pool.cpp
  frame_deduplicator.cpp
  jpeg_encoder.cpp
  movie_writer.cpp
  png_encoder.cpp
  quality_controller.cpp)
add_library(fluocast::stream ALIAS fluocast_stream)
target_compile_features(fluocast_stream PUBLIC cxx_std_20)
target_link_libraries(fluocast_stream
  PUBLIC fluocast::core Threads::Threads
  PRIVATE PkgConfig::TURBOJPEG PNG::PNG fluocast::io fluocast::warnings)
