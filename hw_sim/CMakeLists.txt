# hcm::hw_sim — the simulated cell. So far: depth cameras (rasteriser, noise profiles). The arm plant,
# grippers, people and safety sensors join this same library: add their sources to the matching list below
# (or a new list) and their dependencies to HW_SIM_PUBLIC_DEPS / HW_SIM_PRIVATE_DEPS.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

set(HW_SIM_CAMERA_SOURCES
  src/camera_model.cpp
  src/depth_renderer.cpp
  src/depth_noise.cpp
  src/depth_camera.cpp)

# The cell world: clock, arm plant, grippers, scene, people, safety sensors, cell YAML, recorder.
set(HW_SIM_CELL_SOURCES
  src/arm_plant.cpp
  src/scene.cpp
  src/people.cpp
  src/grippers.cpp
  src/surrounding_sensor.cpp
  src/ws_sensor.cpp
  src/cell_config.cpp
  src/world.cpp
  src/recorder.cpp
  src/settle.cpp)

set(HW_SIM_SOURCES ${HW_SIM_CAMERA_SOURCES} ${HW_SIM_CELL_SOURCES})
set(HW_SIM_PUBLIC_DEPS hcm::geometry Eigen3::Eigen hcm::robot hcm::interface)
# The parts of a cell come from the workpiece registry (one definition for the simulator and the detector).
set(HW_SIM_REGISTRY_DEPS hcm::perception)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
set(HW_SIM_PRIVATE_DEPS yaml-cpp nlohmann_json::nlohmann_json)

hcm_add_module(hw_sim
  SOURCES ${HW_SIM_SOURCES}
  PUBLIC_DEPS ${HW_SIM_PUBLIC_DEPS}
  PRIVATE_DEPS ${HW_SIM_PRIVATE_DEPS} ${HW_SIM_REGISTRY_DEPS})

# The default cell compiled into the library (LoadDefaultCell), re-generated when the YAML changes; URDFs and
# meshes are found through HCM_DATASETS_DIR (overridable by the environment variable of that name).
set(HCM_DEFAULT_CELL_FILE ${CMAKE_SOURCE_DIR}/datasets/cells/default.yaml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${HCM_DEFAULT_CELL_FILE})
file(READ ${HCM_DEFAULT_CELL_FILE} HCM_DEFAULT_CELL_YAML)
configure_file(src/default_cell_yaml.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/hcm/hw_sim/default_cell_yaml.hpp @ONLY)
target_include_directories(hcm_hw_sim PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(hcm_hw_sim PRIVATE HCM_DATASETS_DIR="${CMAKE_SOURCE_DIR}/datasets")

# Physics settling of part piles (src/settle.cpp) when Bullet is installed; without it
# PhysicsSettlingAvailable() is false and a cell asking for `placement: physics` is rejected when built.
find_package(Bullet QUIET)
if(BULLET_FOUND)
  target_include_directories(hcm_hw_sim SYSTEM PRIVATE ${BULLET_INCLUDE_DIRS})
  target_link_libraries(hcm_hw_sim PRIVATE ${BULLET_LIBRARIES})
  target_compile_definitions(hcm_hw_sim PRIVATE HCM_HW_SIM_HAS_BULLET=1)
else()
  message(STATUS "hw_sim: Bullet not found, physics settling of part piles is off (scripts/install-deps.sh installs libbullet-dev)")
endif()
