# CPU twin of the ray caster (double precision), shared by the GL tests and benchmarks.
add_library(fluocast_reference_render STATIC reference_raycaster.cpp reference_downsample.cpp reference_cells.cpp)
add_library(fluocast::reference_render ALIAS fluocast_reference_render)
target_include_directories(fluocast_reference_render PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_compile_features(fluocast_reference_render PUBLIC cxx_std_20)
target_link_libraries(fluocast_reference_render PUBLIC fluocast::core PRIVATE fluocast::warnings)
