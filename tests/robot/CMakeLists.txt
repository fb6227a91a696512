hcm_add_test(model_test.cpp DEPS hcm::robot)
