# Each benchmark lives in bench/<name>/ and defines build/bin/hcm-bench-<name> with hcm_add_bench.
# Every benchmark takes --json PATH and prints a table; `make bench` writes bench/results/<name>.json.
find_package(CLI11 REQUIRED)
# name:module pairs; with HCM_MODULES set, a benchmark whose module is not built is skipped.
foreach(pair dynamics:robot sim:hw_sim planning:planning timing:planning planning_world:planning control:control
             perception:perception transport:transport cell:apps mesh_arm:planning)
  string(REPLACE ":" ";" pair_list ${pair})
  list(GET pair_list 0 name)
  list(GET pair_list 1 module)
  if(HCM_MODULES AND NOT module IN_LIST HCM_MODULES)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/CMakeLists.txt)
    add_subdirectory(${name})
  endif()
endforeach()
