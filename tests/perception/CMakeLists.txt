hcm_add_test(registry_test.cpp DEPS hcm::perception)
hcm_add_test(refiner_test.cpp DEPS hcm::perception)
hcm_add_test(detector_isolated_test.cpp DEPS hcm::perception hcm::hw_sim)
hcm_add_test(detector_errors_test.cpp DEPS hcm::perception hcm::hw_sim)
