# fluocast_label: Synthetic Brainbow, connected components, colour tables and cell tracking
# (SPEC §7–8). Plain data in and out; the GPU job uses server/gpu on the render thread only.
add_library(fluocast_label
  label_volume.cpp
  id_shuffle.cpp
  feature_measure.cpp
  brainbow.cpp
  components.cpp
  sparse_components.cpp
  selection_components.cpp
  tiled_brainbow.cpp
  palette.cpp
  tracking.cpp
  sparse_tracking.cpp
  gpu_label_job.cpp
  label_textures.cpp
  live_run.cpp
  tiled_run.cpp
  live_job.cpp
  batch.cpp)
add_library(fluocast::label ALIAS fluocast_label)
target_include_directories(fluocast_label PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_compile_features(fluocast_label PUBLIC cxx_std_20)
target_link_libraries(fluocast_label PUBLIC fluocast::core fluocast::gpu fluocast::render fluocast::segment PRIVATE fluocast::warnings)

