hcm_add_test(speed_override_test.cpp DEPS hcm::control)
hcm_add_test(joint_trajectory_test.cpp DEPS hcm::control)
hcm_add_test(trajectory_follower_test.cpp DEPS hcm::control)
