find_package(TIFF REQUIRED)
find_package(ZLIB REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(Boost 1.81 REQUIRED CONFIG)  # Boost.JSON, header-only (compiled in boost_json.cpp)
find_package(PkgConfig REQUIRED)
pkg_check_modules(BLOSC REQUIRED IMPORTED_TARGET blosc)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

add_library(fluocast_io
  boost_json.cpp
  buffer_pool.cpp
  atomic_file.cpp
  free_space.cpp
  inflate_cache.cpp
  raw_nrrd_writer.cpp
  data_roots.cpp
  dataset_store.cpp
  file_sequence.cpp
  imagej_metadata.cpp
  io_thread_pool.cpp
  ini_file.cpp
  lsm_metadata.cpp
  nrrd_header.cpp
  nrrd_reader.cpp
  oif_reader.cpp
  ole_file.cpp
  ome_metadata.cpp
  ome_zarr_reader.cpp
  open_dataset.cpp
  plane_source.cpp
  source_survey.cpp
  read_progress.cpp
  text_utils.cpp
  timepoint_cache.cpp
  tiff_file.cpp
  tiff_reader.cpp
  tiff_writer.cpp
  zarr_array.cpp
  zarr_metadata.cpp
  zip_writer.cpp)
add_library(fluocast::io ALIAS fluocast_io)
target_compile_features(fluocast_io PUBLIC cxx_std_20)
target_link_libraries(fluocast_io
  PUBLIC fluocast::core
  PRIVATE TIFF::TIFF ZLIB::ZLIB tinyxml2::tinyxml2 Boost::headers PkgConfig::BLOSC PkgConfig::ZSTD Threads::Threads
          fluocast::warnings)
