# hcm-bench-sim: the default cell stepped at 1 kHz with its sensors and cameras (real-time factor, step time),
# and the depth-camera render benchmark (a 30-part bin at 640×480, N0/N1/N2).
hcm_add_bench(sim SOURCES main.cpp stepping.cpp DEPS hcm::hw_sim hcm::geometry hcm::robot)
