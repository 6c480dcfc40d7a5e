# Embeds the GLSL sources below into a generated C++ table (fluocast::shaders) at build time,
# with CMake alone (embed_shaders.cmake runs in script mode). The list is explicit: no globbing.
set(FLUOCAST_SHADER_FILES
  fullscreen.vert.glsl
  transfer_function.glsl
  ray_setup.glsl
  raycast.frag.glsl
  finish.frag.glsl
  tone.glsl
  colormap.glsl
  image2d.glsl
  compose.frag.glsl
  downsample.frag.glsl
  raycast_shared.glsl
  brick_raycast.frag.glsl
  brick_resolve.frag.glsl
)
# Modules with their own shader folders (shaders/segment/, shaders/label/) append to the list in
# their files.cmake, with paths relative to shaders/ ("segment/diffuse.comp.glsl").
foreach(module segment label)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/files.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${module}/files.cmake)
  endif()
endforeach()

set(_sources "")
foreach(f ${FLUOCAST_SHADER_FILES})
  list(APPEND _sources ${CMAKE_CURRENT_SOURCE_DIR}/${f})
endforeach()
set(_generated ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp)
add_custom_command(
  OUTPUT ${_generated}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${_generated} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}
          "-DFILES=${FLUOCAST_SHADER_FILES}" -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${_sources} ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  COMMENT "Embedding GLSL shaders"
  VERBATIM)

add_library(fluocast_shaders STATIC ${_generated})
add_library(fluocast::shaders ALIAS fluocast_shaders)
target_include_directories(fluocast_shaders PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(fluocast_shaders PUBLIC cxx_std_20)
# The source tree's shader folder, used by tests and `--shader-dir` style dev overrides.
target_compile_definitions(fluocast_shaders INTERFACE FLUOCAST_SHADER_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
