hcm_add_test(command_intake_test.cpp DEPS hcm::manipulation)
hcm_add_test(monitoring_areas_test.cpp DEPS hcm::manipulation)
hcm_add_test(motion_execution_test.cpp DEPS hcm::manipulation hcm::hw_sim)
