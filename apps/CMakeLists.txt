find_package(CLI11 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Data compiled into the binary (the embedded default cell); re-generated when the files change.
set(HCM_DATA ${CMAKE_SOURCE_DIR}/datasets)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${HCM_DATA}/interface/work_command.json ${HCM_DATA}/interface/frames.yaml)
file(READ ${HCM_DATA}/interface/work_command.json HCM_DEFAULT_WORK_COMMAND)
file(READ ${HCM_DATA}/interface/frames.yaml HCM_DEFAULT_FRAMES)
configure_file(src/embedded_data.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_data.hpp @ONLY)

# The `hcm` command. Subcommands live in one file each and register themselves in main.cpp.
add_executable(hcm src/main.cpp src/validate_command.cpp src/demo_command.cpp src/serve_command.cpp
  src/client_command.cpp)
target_include_directories(hcm PRIVATE src ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(hcm PRIVATE hcm::interface hcm::transport CLI11::CLI11 hcm_warnings)
target_compile_definitions(hcm PRIVATE HCM_VERSION="${PROJECT_VERSION}")
