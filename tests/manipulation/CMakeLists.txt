hcm_add_test(command_intake_test.cpp DEPS hcm::manipulation)
