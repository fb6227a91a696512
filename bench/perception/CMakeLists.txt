# hcm-bench-perception: hcm's refiner side by side with PCL point-to-plane ICP and PCL GICP (centred clouds),
# and detection runtime on bulk bins (scenes built by tests/perception/scene_util.hpp with hw_sim).
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search registration)
hcm_add_bench(perception SOURCES refine_bench.cpp detect_bench.cpp
  DEPS hcm::perception hcm::geometry hcm::hw_sim ${PCL_LIBRARIES})
target_include_directories(hcm-bench-perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_include_directories(hcm-bench-perception PRIVATE ${CMAKE_SOURCE_DIR}/tests/perception)
target_compile_definitions(hcm-bench-perception PRIVATE HCM_BENCH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  HCM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# GCC 12 reports -Warray-bounds inside Eigen code instantiated by PCL templates (third-party, not ours).
target_compile_options(hcm-bench-perception PRIVATE -Wno-array-bounds)
