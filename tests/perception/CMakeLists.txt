hcm_add_test(registry_test.cpp DEPS hcm::perception)
hcm_add_test(refiner_test.cpp DEPS hcm::perception)
