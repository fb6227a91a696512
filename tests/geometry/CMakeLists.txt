hcm_add_test(triangle_mesh_test.cpp DEPS hcm::geometry)
hcm_add_test(mesh_io_test.cpp DEPS hcm::geometry)
hcm_add_test(primitives_test.cpp DEPS hcm::geometry)
hcm_add_test(ray_test.cpp DEPS hcm::geometry)
