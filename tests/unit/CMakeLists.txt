# One folder per module under test; each registers its own gtest executables (label `unit`).
foreach(module core io gpu render segment label stream session net app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
