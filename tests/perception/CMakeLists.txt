find_package(Open3D REQUIRED)  # libopen3d-dev: the independent pose in the real-data test
hcm_add_test(registry_test.cpp DEPS hcm::perception)
hcm_add_test(refiner_test.cpp DEPS hcm::perception)
hcm_add_test(detector_isolated_test.cpp DEPS hcm::perception hcm::hw_sim)
hcm_add_test(detector_errors_test.cpp DEPS hcm::perception hcm::hw_sim)
hcm_add_test(discharge_test.cpp DEPS hcm::perception hcm::hw_sim)
hcm_add_test(real_data_test.cpp DEPS hcm::perception Open3D::Open3D)
hcm_add_test(detector_pile_test.cpp DEPS hcm::perception hcm::hw_sim)
