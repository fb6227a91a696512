find_package(nlohmann_json REQUIRED)
hcm_add_bench(mesh_arm SOURCES main.cpp DEPS hcm::planning hcm::robot nlohmann_json::nlohmann_json)
target_compile_definitions(hcm-bench-mesh_arm PRIVATE HCM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
