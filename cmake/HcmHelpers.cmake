# Shared build rules for hcm's own targets: warnings, sanitizers, one-line library/test/bench macros.

# Compile options for hcm's own code (never pushed onto third-party code).
add_library(hcm_warnings INTERFACE)
target_compile_options(hcm_warnings INTERFACE -Wall -Wextra -Wpedantic -Wnon-virtual-dtor
  $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local> $<$<CXX_COMPILER_ID:Clang>:-Wshadow-uncaptured-local>)
if(HCM_WERROR)
  target_compile_options(hcm_warnings INTERFACE -Werror)
endif()

if(HCM_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address)
elseif(HCM_SANITIZE STREQUAL "undefined")
  add_compile_options(-fsanitize=undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=undefined)
elseif(HCM_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread)
  add_link_options(-fsanitize=thread)
elseif(NOT HCM_SANITIZE STREQUAL "")
  message(FATAL_ERROR "HCM_SANITIZE must be empty, address, undefined or thread (got '${HCM_SANITIZE}')")
endif()

# Fuzz builds instrument every hcm library for coverage so libFuzzer sees inside the decoders.
if(HCM_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HCM_BUILD_FUZZ needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# hcm_add_module(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Defines library hcm_<name> with alias hcm::<name>; public headers in <name>/include.
function(hcm_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(hcm_${name} ${ARG_SOURCES})
  add_library(hcm::${name} ALIAS hcm_${name})
  target_include_directories(hcm_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(hcm_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS} hcm_warnings)
  set_target_properties(hcm_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# hcm_add_test(<unit>_test.cpp DEPS ... [LABELS ...]), called from tests/<module>/CMakeLists.txt:
# one unit, one test file, one line. The target is <module>_<unit>_test in build/bin/tests/.
function(hcm_add_test file)
  cmake_parse_arguments(ARG "" "" "DEPS;LABELS" ${ARGN})
  get_filename_component(unit ${file} NAME_WE)
  get_filename_component(dir ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  set(target "${dir}_${unit}")
  add_executable(${target} ${file})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main hcm_warnings)
  # Tests read only the repository (datasets/, tests/data/), so a clone anywhere passes.
  target_compile_definitions(${target} PRIVATE HCM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin/tests)
  include(GoogleTest)
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${dir};${ARG_LABELS}")
endfunction()

# hcm_add_bench(<name> SOURCES ... DEPS ...): an executable build/bin/hcm-bench-<name>, with bench/'s shared
# headers (bench_cli.hpp: CLI11 options, --help, errors as one line and exit 2; bench_stats.hpp).
function(hcm_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(hcm-bench-${name} ${ARG_SOURCES})
  target_include_directories(hcm-bench-${name} PRIVATE ${PROJECT_SOURCE_DIR}/bench)
  target_link_libraries(hcm-bench-${name} PRIVATE ${ARG_DEPS} CLI11::CLI11 hcm_warnings)
endfunction()
