# hcm::perception — work detection and discharge-position detection from depth images; the workpiece
# registry (models, symmetries, grasp sets). PCL, Ceres, OpenCV stay inside .cpp files (private deps).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(Ceres REQUIRED)

hcm_add_module(perception
  SOURCES
    src/kd_tree.cpp
    src/point_cloud.cpp
    src/workpiece_registry.cpp
    src/pose_refiner.cpp
    src/ppf.cpp
    src/segmentation.cpp
    src/work_detector.cpp
  PUBLIC_DEPS hcm::interface hcm::geometry Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp Ceres::ceres)
