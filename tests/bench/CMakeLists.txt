# One folder per module (each registers its own targets); folders appear as modules land.
foreach(module render segment label io net)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
