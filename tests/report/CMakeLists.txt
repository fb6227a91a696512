find_package(PNG REQUIRED)
hcm_add_test(canvas_test.cpp DEPS hcm::report PNG::PNG)
hcm_add_test(chart_test.cpp DEPS hcm::report)
