# CPU twins and procedural ground truth for the label tests and benchmarks.
add_library(fluocast_label_reference STATIC reference_label.cpp synthetic_cells.cpp tracking_series.cpp)
add_library(fluocast::label_reference ALIAS fluocast_label_reference)
target_include_directories(fluocast_label_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fluocast_label_reference PUBLIC fluocast::label PRIVATE fluocast::warnings)
