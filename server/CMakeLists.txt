# Modules in dependency order (DESIGN.md): core <- io, gpu <- render, segment, label; stream <- session <- net <- app.
foreach(module core io gpu render segment label stream session net app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
