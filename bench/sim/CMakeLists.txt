# hcm-bench-sim: for now the depth-camera render benchmark (a 30-part bin at 640×480, N0/N1/N2). The whole
# simulator's keys (real_time_factor, step_us_p50) are written as null until the stepping loop exists.
hcm_add_bench(sim SOURCES main.cpp DEPS hcm::hw_sim hcm::geometry)
