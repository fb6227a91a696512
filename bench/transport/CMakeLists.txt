hcm_add_bench(transport SOURCES transport_bench.cpp DEPS hcm::transport)
