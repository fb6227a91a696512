find_package(nlohmann_json REQUIRED)
hcm_add_bench(timing SOURCES main.cpp DEPS hcm::planning hcm::robot nlohmann_json::nlohmann_json)
target_compile_definitions(hcm-bench-timing PRIVATE HCM_DEFAULT_MBM_DIR="${PROJECT_SOURCE_DIR}/datasets/benchmarks/mbm")
