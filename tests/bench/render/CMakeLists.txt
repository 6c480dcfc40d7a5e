# Render + encode benchmark (label `bench`): JSON into the build tree, bounded to a few seconds
# per configuration so it stays short on llvmpipe.
add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE fluocast::render fluocast::stream fluocast::warnings)
set_target_properties(render_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
# ctest: a small demo at small sizes so the run stays well under 20 s on a shared llvmpipe; run
# the binary without --demo-dims/--sizes for the full 256x256x64 demo at 512² and 1024².
add_test(NAME render_bench COMMAND render_bench --frames 2 --seconds 1 --demo-dims 64x64x16 --sizes 128,256
         --out ${CMAKE_BINARY_DIR}/bench/render_bench.json)
set_tests_properties(render_bench PROPERTIES LABELS bench TIMEOUT 300)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/bench)

# Speed against error: sample distance vs PSNR, JPEG quality vs bytes/PSNR, empty-space skipping.
find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG_BENCH REQUIRED IMPORTED_TARGET libturbojpeg)
add_executable(quality_bench quality_bench.cpp)
target_link_libraries(quality_bench PRIVATE fluocast::render fluocast::stream fluocast::reference_render
                      PkgConfig::TURBOJPEG_BENCH fluocast::warnings)
set_target_properties(quality_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME render_quality_bench COMMAND quality_bench --size 96 --frames 2 --demo-dims 64x64x16
         --out ${CMAKE_BINARY_DIR}/bench/render_quality_bench.json)
set_tests_properties(render_quality_bench PROPERTIES LABELS bench TIMEOUT 300)

# The plot script on the quality JSON (text tables when matplotlib is absent).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  set_tests_properties(render_quality_bench PROPERTIES FIXTURES_SETUP render_quality_json)
  add_test(NAME render_plot_bench COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/bench/plot_bench.py
           ${CMAKE_BINARY_DIR}/bench/render_quality_bench.json --text)
  set_tests_properties(render_plot_bench PROPERTIES LABELS bench FIXTURES_REQUIRED render_quality_json
                       PASS_REGULAR_EXPRESSION "resolution scale")
endif()

# Large data (issue #9): bricking under a GPU budget and the pyramid, JSON. ctest runs a 256x256x64
# volume (the JSON records the size); `large_data_bench --full` is the 2048x2048x256 u16 (2 GiB) case.
add_executable(large_data_bench large_data_bench.cpp)
target_link_libraries(large_data_bench PRIVATE fluocast::render fluocast::warnings)
set_target_properties(large_data_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME large_data_bench COMMAND large_data_bench --dims 256x256x64 --size 96 --frames 4 --seconds 4
         --out ${CMAKE_BINARY_DIR}/bench/large_data_bench.json)
set_tests_properties(large_data_bench PROPERTIES LABELS bench TIMEOUT 300)
