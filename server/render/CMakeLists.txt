find_package(PNG REQUIRED)

add_library(fluocast_render
  brick_cache.cpp
  brick_label_cache.cpp
  brick_layout.cpp
  brick_loader.cpp
  brick_occupancy.cpp
  brick_renderer.cpp
  cell_worker.cpp
  default_scene.cpp
  frame_benchmark.cpp
  frame_setup.cpp
  image_file.cpp
  image_passes.cpp
  image_pool.cpp
  host_label_ids.cpp
  label_bricks.cpp
  layer_cache.cpp
  level_pyramid.cpp
  occupancy_grid.cpp
  probe.cpp
  readback.cpp
  render_thread.cpp
  streamed_brick_ranges.cpp
  streamed_pyramid.cpp
  volume_renderer.cpp
  volume_texture_cache.cpp)
add_library(fluocast::render ALIAS fluocast_render)
target_include_directories(fluocast_render PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_compile_features(fluocast_render PUBLIC cxx_std_20)
target_link_libraries(fluocast_render
  PUBLIC fluocast::core Threads::Threads
  PRIVATE fluocast::gpu PNG::PNG fluocast::warnings)
