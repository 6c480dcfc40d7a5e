# CPU twin of the segment engine (double precision), shared by the GL tests and benchmarks.
add_library(fluocast_reference_segment STATIC paint_reference.cpp synthetic_tubes.cpp weight_map_reference.cpp)
add_library(fluocast::reference_segment ALIAS fluocast_reference_segment)
target_include_directories(fluocast_reference_segment PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_compile_features(fluocast_reference_segment PUBLIC cxx_std_20)
target_link_libraries(fluocast_reference_segment PUBLIC fluocast::segment fluocast::reference_render Threads::Threads PRIVATE fluocast::warnings)
