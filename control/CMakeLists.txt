# control/: trajectory following with a speed override along the path, computed-torque control, supervision.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)

set(HCM_CONTROL_SOURCES
  src/joint_trajectory.cpp
  src/speed_override.cpp
  src/trajectory_follower.cpp
  src/supervision.cpp
  src/config.cpp
)
set(HCM_CONTROL_PUBLIC_DEPS Eigen3::Eigen)

if(TARGET hcm::interface)
  list(APPEND HCM_CONTROL_PUBLIC_DEPS hcm::interface)
endif()
# The computed-torque controller and the arm controller need the robot model (robot/).
if(TARGET hcm::robot)
  list(APPEND HCM_CONTROL_SOURCES src/computed_torque.cpp src/arm_controller.cpp)
  list(APPEND HCM_CONTROL_PUBLIC_DEPS hcm::robot)
endif()

hcm_add_module(control SOURCES ${HCM_CONTROL_SOURCES} PUBLIC_DEPS ${HCM_CONTROL_PUBLIC_DEPS} PRIVATE_DEPS yaml-cpp)
if(NOT TARGET hcm::interface)
  # interface/ is being written concurrently; until its target exists, use its (header-only) AreaCategory.
  target_include_directories(hcm_control PUBLIC ${CMAKE_SOURCE_DIR}/interface/include)
endif()
