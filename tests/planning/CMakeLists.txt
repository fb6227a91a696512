hcm_add_test(collision_world_test.cpp DEPS hcm::planning)
hcm_add_test(mbm_problem_test.cpp DEPS hcm::planning)
hcm_add_test(sphere_checker_test.cpp DEPS hcm::planning hcm::robot)
