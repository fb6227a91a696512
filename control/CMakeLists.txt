# control/: trajectory following with a speed override along the path, computed-torque control, supervision.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)

hcm_add_module(control
  SOURCES src/joint_trajectory.cpp src/speed_override.cpp src/trajectory_follower.cpp src/supervision.cpp
          src/config.cpp src/computed_torque.cpp src/arm_controller.cpp
  PUBLIC_DEPS hcm::robot hcm::interface Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp)
