# Each benchmark lives in bench/<name>/ and defines build/bin/hcm-bench-<name> with hcm_add_bench.
# Every benchmark takes --json PATH and prints a table; `make bench` writes bench/results/<name>.json.
foreach(name dynamics sim sim_step planning control perception transport)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/CMakeLists.txt)
    add_subdirectory(${name})
  endif()
endforeach()
