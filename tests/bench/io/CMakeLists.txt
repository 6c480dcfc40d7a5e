find_package(TIFF REQUIRED)
add_executable(io_bench io_bench.cpp)
target_link_libraries(io_bench PRIVATE fluocast::io TIFF::TIFF fluocast::warnings)
set_target_properties(io_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
# ctest keeps it short (best of 2); run bench/io_bench OUT.json 5 for steadier figures.
add_test(NAME io_bench COMMAND io_bench ${CMAKE_BINARY_DIR}/bench/io_bench.json 2)
set_tests_properties(io_bench PROPERTIES LABELS bench TIMEOUT 60)
