# hcm::geometry — triangle meshes, mesh file I/O (PLY, OFF), procedural primitives and part shapes, ray
# intersection. Eigen only; shared by hw_sim, perception, planning and the robot model.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

hcm_add_module(geometry
  SOURCES
    src/triangle_mesh.cpp
    src/mesh_io.cpp
    src/primitives.cpp
    src/ray.cpp
    src/random.cpp
  PUBLIC_DEPS Eigen3::Eigen)
