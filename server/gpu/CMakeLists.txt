find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)

add_library(fluocast_gpu
  egl_context.cpp
  gl_objects.cpp
  shader_library.cpp)
add_library(fluocast::gpu ALIAS fluocast_gpu)
target_include_directories(fluocast_gpu PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_compile_features(fluocast_gpu PUBLIC cxx_std_20)
# libOpenGL (glvnd) exports every GL 4.5 entry point, so prototypes link directly: no loader.
target_link_libraries(fluocast_gpu
  PUBLIC fluocast::core OpenGL::OpenGL OpenGL::EGL
  PRIVATE fluocast::shaders fluocast::warnings)
