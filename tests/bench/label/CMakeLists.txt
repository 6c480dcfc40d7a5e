# Label benchmark (label `bench`): Brainbow colorization time against volume size (GPU job and CPU
# engine), accuracy against ground truth, GPU connected components against CPU union-find, and
# tracking link recovery, as JSON in the build tree.
add_executable(label_bench label_bench.cpp)
target_link_libraries(label_bench PRIVATE fluocast::label fluocast::label_reference fluocast::warnings)
set_target_properties(label_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
# ctest: small sizes and few iterations so the run stays well under 20 s on llvmpipe. On a GPU run
# `label_bench --thesis` for the thesis' 512×512×85 with its 2 × 200 iterations (Fig. 5.7).
add_test(NAME label_bench COMMAND label_bench --sizes 64x64x16,128x128x32 --iterations 20
         --out ${CMAKE_BINARY_DIR}/bench/label_bench.json)
set_tests_properties(label_bench PROPERTIES LABELS bench TIMEOUT 300)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
# Sparse tracking (issue #9 p5) against whole label volumes: peak RSS and seconds per timepoint of
# each, on the event series, with threshold components (the same labels: fails when the tracks
# differ) and with Brainbow (whole vs tiled, CPU engine: fails when the event counts differ).
add_executable(sparse_tracking_bench sparse_tracking_bench.cpp)
target_link_libraries(sparse_tracking_bench PRIVATE fluocast::label fluocast::label_reference fluocast::warnings)
set_target_properties(sparse_tracking_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME sparse_tracking_bench COMMAND sparse_tracking_bench --sizes 128x128x32,256x256x64
         --brainbow-sizes 128x128x32,256x256x64
         --out ${CMAKE_BINARY_DIR}/bench/sparse_tracking_bench.json)
set_tests_properties(sparse_tracking_bench PROPERTIES LABELS bench TIMEOUT 300)
# Brainbow tile by tile (issue #9 p5) against the whole-volume run: time and agreement per tile
# core and halo on touching cells (CPU engine), and the former threshold stand-in.
add_executable(tiled_brainbow_bench tiled_brainbow_bench.cpp)
target_link_libraries(tiled_brainbow_bench PRIVATE fluocast::label fluocast::label_reference fluocast::warnings)
set_target_properties(tiled_brainbow_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME tiled_brainbow_bench COMMAND tiled_brainbow_bench --dims 96x96x48 --cells 8x8x3 --cores 32 --halos 2,4,8
         --out ${CMAKE_BINARY_DIR}/bench/tiled_brainbow_bench.json)
set_tests_properties(tiled_brainbow_bench PROPERTIES LABELS bench TIMEOUT 300)
