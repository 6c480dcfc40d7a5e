add_library(fluocast_core
  camera.cpp
  dataset.cpp
  demo_dataset.cpp
  histogram.cpp
  json_text.cpp
  result.cpp
  scene.cpp
  level_chain.cpp
  value_range_grid.cpp
  volume.cpp)
add_library(fluocast::core ALIAS fluocast_core)
target_include_directories(fluocast_core PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_compile_features(fluocast_core PUBLIC cxx_std_20)
target_compile_definitions(fluocast_core PUBLIC GLM_FORCE_CXX17 GLM_ENABLE_EXPERIMENTAL)
target_link_libraries(fluocast_core PUBLIC glm::glm Threads::Threads PRIVATE fluocast::warnings)
