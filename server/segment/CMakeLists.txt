find_package(ZLIB REQUIRED)
# Paint selection (SPEC §6): brush projection, GPU morphological diffusion, masks, channel calcs.
add_library(fluocast_segment
  brick_list.cpp
  brush.cpp
  brush_engine.cpp
  channel_calc.cpp
  gpu_volumes.cpp
  live_selection.cpp
  sparse_mask.cpp
  sparse_mask_file.cpp
  selection_export.cpp
  mask_history.cpp
  mask_stats.cpp
  seed_growth.cpp
  segment_command.cpp
  stroke_raster.cpp
  view_projection.cpp
  weight_map.cpp)
add_library(fluocast::segment ALIAS fluocast_segment)
target_include_directories(fluocast_segment PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_compile_features(fluocast_segment PUBLIC cxx_std_20)
target_link_libraries(fluocast_segment
  PUBLIC fluocast::core fluocast::gpu fluocast::render
  PRIVATE fluocast::io ZLIB::ZLIB fluocast::warnings)
