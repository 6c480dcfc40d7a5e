cmake_minimum_required(VERSION 3.25)
project(fluocast VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(FLUOCAST_BUILD_TESTS "Build the test suites" ON)
option(FLUOCAST_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)

# Warnings for our own targets; -Werror and sanitizers live in CMakePresets.json.
add_library(fluocast_warnings INTERFACE)
target_compile_options(fluocast_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
add_library(fluocast::warnings ALIAS fluocast_warnings)

find_package(Threads REQUIRED)
find_package(glm REQUIRED)

include(cmake/FluocastHelpers.cmake)

add_subdirectory(protocol)
add_subdirectory(shaders)
add_subdirectory(server)

if(FLUOCAST_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
