# Input-to-frame latency over loopback against the real binary (label `bench`): JSON into the
# build tree. The ctest run uses a small demo and few inputs so it stays short on llvmpipe; run
# the binary by hand with --demo-size 256x256x64 --size 512x512 for the full configuration.
add_executable(net_latency_bench latency_bench.cpp)
target_link_libraries(net_latency_bench PRIVATE fluocast_test_net_support fluocast::warnings)
target_compile_definitions(net_latency_bench PRIVATE FLUOCAST_BINARY="$<TARGET_FILE:fluocast>")
set_target_properties(net_latency_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(net_latency_bench fluocast)
add_test(NAME net_latency_bench COMMAND net_latency_bench --demo-size 64x64x16 --size 128x128 --inputs 24 --clients 1,4
         --out ${CMAKE_BINARY_DIR}/bench/net_latency_bench.json)
set_tests_properties(net_latency_bench PROPERTIES LABELS bench TIMEOUT 300)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/bench)

# Time-series playback from disk (issue #3): a series larger than --cache-mb, without and with
# prefetch. Short in ctest; raise --timepoints/--size/--seconds by hand for a fuller picture.
add_executable(net_playback_bench playback_bench.cpp)
target_link_libraries(net_playback_bench PRIVATE fluocast_test_net_support fluocast::io fluocast::warnings)
target_compile_definitions(net_playback_bench PRIVATE FLUOCAST_BINARY="$<TARGET_FILE:fluocast>")
set_target_properties(net_playback_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(net_playback_bench fluocast)
add_test(NAME net_playback_bench COMMAND net_playback_bench --timepoints 40 --size 64x64x128 --cache-mb 16 --fps 60
         --seconds 3 --prefetch 0,4 --out ${CMAKE_BINARY_DIR}/bench/net_playback_bench.json)
set_tests_properties(net_playback_bench PROPERTIES LABELS bench TIMEOUT 300)

# Load (issue #5): 1, 4, 16, 64 clients on one session and 8 sessions x 4 clients; fps, latency,
# fairness, server CPU, renders/s, bytes/s per tier. Five phases of --seconds each plus joins.
add_executable(net_load_bench load_bench.cpp)
target_link_libraries(net_load_bench PRIVATE fluocast_test_net_support fluocast::warnings Threads::Threads)
target_compile_definitions(net_load_bench PRIVATE FLUOCAST_BINARY="$<TARGET_FILE:fluocast>")
set_target_properties(net_load_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(net_load_bench fluocast)
add_test(NAME net_load_bench COMMAND net_load_bench --demo-size 32x32x8 --size 64 --seconds 2
         --out ${CMAKE_BINARY_DIR}/bench/net_load_bench.json)
set_tests_properties(net_load_bench PROPERTIES LABELS bench TIMEOUT 120)

# Stroke-to-visible-frame latency of paint selection (issue #6) against the multithreaded CPU twin.
add_executable(stroke_latency_bench stroke_latency_bench.cpp)
target_link_libraries(stroke_latency_bench PRIVATE fluocast_test_net_support fluocast::session fluocast::reference_segment
                      fluocast::warnings)
target_compile_definitions(stroke_latency_bench PRIVATE FLUOCAST_BINARY="$<TARGET_FILE:fluocast>")
set_target_properties(stroke_latency_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(stroke_latency_bench fluocast)
# Short: 64³ and 128³, 4 strokes (2 on the CPU twin). `stroke_latency_bench --full` adds 256³.
add_test(NAME stroke_latency_bench COMMAND stroke_latency_bench --sizes 64,128 --view 128 --strokes 4 --cpu-strokes 2
         --out ${CMAKE_BINARY_DIR}/bench/stroke_latency_bench.json)
set_tests_properties(stroke_latency_bench PROPERTIES LABELS bench TIMEOUT 300)
