# Each module's tests live in tests/<module>/ and register one file per line with hcm_add_test.
foreach(module interface geometry robot perception planning control hw_sim manipulation transport apps e2e)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
