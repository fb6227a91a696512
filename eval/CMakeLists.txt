# hcm::eval — offline evaluation: BOP dataset writer/reader, metrics (MSSD/MSPD/ADD-S/AR, AP, grasp and
# discharge scores, ECE), the dataset generator (`hcm datagen`) and the evaluator with its report (`hcm eval`).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(PNG REQUIRED)

hcm_add_module(eval
  SOURCES
    src/metrics.cpp
    src/bop.cpp
    src/grasp_truth.cpp
    src/dataset_models.cpp
    src/datagen.cpp
    src/evaluator.cpp
    src/report_draw.cpp
  PUBLIC_DEPS hcm::geometry hcm::perception hcm::hw_sim hcm::report Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json yaml-cpp PNG::PNG)
