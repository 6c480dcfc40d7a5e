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
target_link_libraries(large_data_bench PRIVATE fluocast::render fluocast::segment fluocast::io fluocast::warnings)
set_target_properties(large_data_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME large_data_bench COMMAND large_data_bench --dims 256x256x64 --size 96 --frames 4 --seconds 4
         --out ${CMAKE_BINARY_DIR}/bench/large_data_bench.json)
set_tests_properties(large_data_bench PROPERTIES LABELS bench TIMEOUT 300)

# Side by side with VTK's vtkGPUVolumeRayCastMapper (issue #4 point 12): the fluocast half (timing,
# CPU-twin references, volume and camera poses) and vtk_compare.py, which renders the VTK half on an
# EGL surfaceless context. Needs python3-vtk9 (deploy/apt-packages.txt); skipped (exit 77) without.
add_executable(vtk_compare_fluocast vtk_compare_fluocast.cpp)
target_link_libraries(vtk_compare_fluocast PRIVATE fluocast::render fluocast::reference_render fluocast::warnings)
set_target_properties(vtk_compare_fluocast PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_library(vtk_glew_shim MODULE vtk_glew_shim.c)
target_link_libraries(vtk_glew_shim PRIVATE ${CMAKE_DL_LIBS})
set_target_properties(vtk_glew_shim PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests PREFIX "")
# The interpreter that has VTK: Debian's python3-vtk9 lives in /usr/bin/python3, which need not be
# the Python found first (a pyenv or venv one).
set(FLUOCAST_VTK_PYTHON "")
foreach(candidate IN ITEMS "${Python3_EXECUTABLE}" /usr/bin/python3)
  if(candidate AND FLUOCAST_VTK_PYTHON STREQUAL "")
    execute_process(COMMAND ${candidate} -c "import numpy, vtkmodules.vtkRenderingVolumeOpenGL2"
                    RESULT_VARIABLE vtk_probe OUTPUT_QUIET ERROR_QUIET)
    if(vtk_probe EQUAL 0)
      set(FLUOCAST_VTK_PYTHON "${candidate}")
    endif()
  endif()
endforeach()
if(FLUOCAST_VTK_PYTHON STREQUAL "")
  set(FLUOCAST_VTK_PYTHON "${Python3_EXECUTABLE}")  # the script then reports the skip
endif()
if(FLUOCAST_VTK_PYTHON)
  add_test(NAME render_vtk_compare
           COMMAND ${FLUOCAST_VTK_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/vtk_compare.py
                   --fluocast-tool $<TARGET_FILE:vtk_compare_fluocast> --glew-shim $<TARGET_FILE:vtk_glew_shim>
                   --work-dir ${CMAKE_BINARY_DIR}/bench/vtk_compare --out ${CMAKE_BINARY_DIR}/bench/render_vtk_compare.json
                   --size 96 --frames 4 --references 2 --demo-dims 64x64x16)
  set_tests_properties(render_vtk_compare PROPERTIES LABELS bench TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()
