find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# The in-process simulated cell (hw_sim + perception services + the function), for `hcm demo` and tests/e2e.
add_library(hcm_sim_cell STATIC src/sim_cell.cpp)
add_library(hcm::sim_cell ALIAS hcm_sim_cell)
target_include_directories(hcm_sim_cell PUBLIC include)
target_link_libraries(hcm_sim_cell PUBLIC hcm::manipulation hcm::hw_sim hcm::perception PRIVATE hcm_warnings)

# The `hcm` command. Subcommands live in one file each and register themselves in main.cpp.
add_executable(hcm src/main.cpp src/validate_command.cpp src/demo_command.cpp src/serve_command.cpp src/serve_cell.cpp
  src/client_command.cpp src/datagen_command.cpp src/eval_command.cpp
  src/read_all.cpp)
target_include_directories(hcm PRIVATE src)
target_link_libraries(hcm PRIVATE hcm::interface hcm::transport hcm::manipulation hcm::hw_sim hcm::sim_cell hcm::report hcm::eval
  nlohmann_json::nlohmann_json CLI11::CLI11 hcm_warnings)
target_compile_definitions(hcm PRIVATE HCM_VERSION="${PROJECT_VERSION}")
