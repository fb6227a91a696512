# hcm::common: what every module may use and that needs no third-party library (HCM_THROW_UNLESS).
hcm_add_module(common SOURCES src/throw.cpp)
