find_package(nlohmann_json 3 REQUIRED)
hcm_add_test(metrics_test.cpp DEPS hcm::eval)
hcm_add_test(bop_test.cpp DEPS hcm::eval)
hcm_add_test(datagen_test.cpp DEPS hcm::eval nlohmann_json::nlohmann_json)
