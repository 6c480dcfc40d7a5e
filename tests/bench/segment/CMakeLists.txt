# Paint-selection benchmark (label `bench`): GPU diffusion iterations/s and voxels/s against the
# multithreaded CPU twin, stroke-to-mask latency and GPU-vs-twin accuracy, as JSON in the build tree.
add_executable(segment_bench segment_bench.cpp)
target_link_libraries(segment_bench PRIVATE fluocast::segment fluocast::reference_segment fluocast::io fluocast::warnings)
set_target_properties(segment_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
# ctest: 64³ and 128³ regions with few iterations so the run stays well under 20 s on llvmpipe;
# run `segment_bench --full` (sizes 64,128,256, growth 64,128) for the full table.
add_test(NAME segment_bench COMMAND segment_bench --sizes 64,128 --growth-sizes 64 --iterations 4
         --out ${CMAKE_BINARY_DIR}/bench/segment_bench.json)
set_tests_properties(segment_bench PROPERTIES LABELS bench TIMEOUT 300)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
