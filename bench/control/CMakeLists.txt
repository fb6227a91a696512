hcm_add_bench(control SOURCES main.cpp DEPS hcm::control hcm::robot)
target_compile_definitions(hcm-bench-control PRIVATE HCM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
