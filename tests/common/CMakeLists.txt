hcm_add_test(throw_test.cpp DEPS hcm::common GTest::gmock)
