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
  src/ws_sensor.cpp)

set(HW_SIM_SOURCES ${HW_SIM_CAMERA_SOURCES} ${HW_SIM_CELL_SOURCES})
set(HW_SIM_PUBLIC_DEPS hcm::geometry Eigen3::Eigen hcm::robot hcm::interface)
set(HW_SIM_PRIVATE_DEPS)

hcm_add_module(hw_sim
  SOURCES ${HW_SIM_SOURCES}
  PUBLIC_DEPS ${HW_SIM_PUBLIC_DEPS}
  PRIVATE_DEPS ${HW_SIM_PRIVATE_DEPS})
