# hcm::robot — robot model from URDF, kinematics, dynamics, IK, collision geometry (primitives and meshes,
# the meshes read through hcm::geometry and covered by spheres).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(urdfdom REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(yaml-cpp REQUIRED)

hcm_add_module(robot
  SOURCES src/model.cpp src/data.cpp src/kinematics.cpp src/dynamics.cpp src/collision.cpp src/ik.cpp
          src/sphere_cover.cpp src/resource.cpp
  PUBLIC_DEPS hcm::geometry Eigen3::Eigen
  PRIVATE_DEPS hcm::common urdfdom::urdfdom_model tinyxml2::tinyxml2 yaml-cpp)
