find_package(nlohmann_json REQUIRED)
hcm_add_bench(planning_world SOURCES main.cpp DEPS hcm::planning hcm::geometry nlohmann_json::nlohmann_json)
target_compile_definitions(hcm-bench-planning_world PRIVATE
  HCM_DEFAULT_MBM_DIR="${PROJECT_SOURCE_DIR}/datasets/benchmarks/mbm"
  HCM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
