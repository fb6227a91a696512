cmake_minimum_required(VERSION 3.25)
# C is declared because PCL's VTK dependency looks for MPI::MPI_C on Debian 12 (see docs/architecture.md).
project(hcm VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(HCM_BUILD_TESTS "Build the unit and end-to-end tests" ON)
option(HCM_BUILD_BENCH "Build the benchmarks" ON)
option(HCM_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(HCM_WERROR "Treat warnings in hcm's own code as errors (on in CI)" OFF)
set(HCM_SANITIZE "" CACHE STRING "Sanitizer build: empty, address, undefined or thread")
set_property(CACHE HCM_SANITIZE PROPERTY STRINGS "" address undefined thread)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(HcmHelpers)

if(HCM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

# Modules in dependency order. A module's folder exists only once real code lives in it.
foreach(module interface geometry robot perception planning control hw_sim manipulation transport apps)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

if(HCM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(HCM_BUILD_BENCH AND EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
