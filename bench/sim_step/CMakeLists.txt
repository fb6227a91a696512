hcm_add_bench(sim_step SOURCES main.cpp DEPS hcm::hw_sim hcm::robot)
