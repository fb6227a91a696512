find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)

hcm_add_module(interface
  SOURCES src/types.cpp src/frames.cpp src/validation.cpp src/json.cpp src/ports.cpp src/subsystem_ids.cpp
          src/clock.cpp
  PUBLIC_DEPS Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json yaml-cpp)

if(HCM_BUILD_FUZZ)
  add_executable(hcm-fuzz-json fuzz/json_fuzz.cpp)
  target_link_options(hcm-fuzz-json PRIVATE -fsanitize=fuzzer)
  target_link_libraries(hcm-fuzz-json PRIVATE hcm::interface hcm_warnings)
endif()
