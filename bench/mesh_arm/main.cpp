// hcm-bench-mesh_arm: what collision meshes cost. The UR5e + vacuum tool with its collision primitives
// (datasets/robots/ur5e_vacuum.urdf) against the same arm with every primitive replaced by a mesh
// (tests/data/robot/hcm_mesh_arm): model load time (meshes read and covered), spheres per link and how far
// each cover reaches beyond its mesh, and the per-state cost of the sphere checker and of the exact FCL
// check in the default cell's bin.
//   hcm-bench-mesh_arm [--excess M] [--json PATH]   (--excess: SphereCoverOptions::max_excess, default 0.01)
// Times: load, median of 3 loads (wall clock); per state, median over 5 batches of 400 random states
// (thread CPU time). Prints a Markdown table.
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "../bench_stats.hpp"
#include "hcm/planning/exact_validator.hpp"
#include "hcm/planning/sphere_checker.hpp"

namespace {

using namespace hcm;

const std::string kSource = HCM_SOURCE_DIR;

planning::CollisionWorld BinWorld() {
  planning::CollisionWorld world;
  const Eigen::Vector3d c(0.5, 0.0, 0.0);
  auto box = [&](const std::string& name, const Eigen::Vector3d& centre, const Eigen::Vector3d& size) {
    world.Add(planning::Primitive::Box(name, Eigen::Isometry3d(Eigen::Translation3d(c + centre)), size));
  };
  box("bin/floor", {0, 0, 0.005}, {0.4, 0.3, 0.01});
  box("bin/wall-x", {-0.195, 0, 0.075}, {0.01, 0.3, 0.15});
  box("bin/wall+x", {0.195, 0, 0.075}, {0.01, 0.3, 0.15});
  box("bin/wall-y", {0, -0.145, 0.075}, {0.4, 0.01, 0.15});
  box("bin/wall+y", {0, 0.145, 0.075}, {0.4, 0.01, 0.15});
  return world;
}

template <class F>
double MedianPerStateUs(const std::vector<Eigen::VectorXd>& states, F&& f) {
  std::vector<double> per_state;
  for (int batch = 0; batch < 5; ++batch) {
    const double t0 = bench::ThreadCpuSeconds();
    for (const Eigen::VectorXd& q : states) f(q);
    per_state.push_back((bench::ThreadCpuSeconds() - t0) * 1e6 / static_cast<double>(states.size()));
  }
  return bench::Percentile(per_state, 0.5);
}

nlohmann::json Measure(const std::string& name, const std::string& urdf, double excess) {
  robot::LoadOptions options;
  options.sphere_cover.max_excess = excess;
  options.package_path = {kSource + "/tests/data/robot"};
  options.use_package_path_environment = false;
  std::vector<double> loads;
  for (int k = 0; k < 3; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    robot::RobotModel::FromUrdfFile(urdf, options);
    loads.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(urdf, options);
  const std::vector<robot::LinkPair> disabled = robot::DisabledCollisionPairs(model, {});
  planning::SphereChecker checker(model, disabled);
  planning::ExactValidator exact(model, disabled);
  const planning::CollisionWorld world = BinWorld();
  checker.SetWorld(world);
  exact.SetWorld(world);
  std::mt19937 rng(5);
  std::vector<Eigen::VectorXd> states;
  for (int k = 0; k < 400; ++k) {
    Eigen::VectorXd q(model.dof());
    for (int i = 0; i < model.dof(); ++i)
      q[i] = std::uniform_real_distribution<double>(std::max(-M_PI, model.PositionMin()[i]),
                                                    std::min(M_PI, model.PositionMax()[i]))(rng);
    states.push_back(q);
  }
  int valid = 0;
  const double sphere_us =
      MedianPerStateUs(states, [&](const Eigen::VectorXd& q) { valid += checker.IsValid(q); });
  const double exact_us =
      MedianPerStateUs(states, [&](const Eigen::VectorXd& q) { exact.CheckState(q, 0.005, false); });
  nlohmann::json links = nlohmann::json::array();
  for (const robot::LinkFrame& link : model.links()) {
    for (const robot::CollisionShape& shape : link.collision) {
      if (shape.type != robot::ShapeType::kMesh) continue;
      const robot::SphereCoverStats& s = shape.mesh_cover;
      links.push_back({{"link", link.name},
                       {"mesh", shape.mesh_filename},
                       {"faces", s.mesh_faces},
                       {"spheres", s.spheres},
                       {"max_excess_mm", s.max_excess_bound * 1e3},
                       {"volume_ratio", s.volume_ratio},
                       {"cover_ms", s.seconds * 1e3}});
    }
  }
  return {{"robot", name},
          {"load_s_p50", bench::Percentile(loads, 0.5)},
          {"spheres", robot::TotalSphereCount(model)},
          {"exact_shapes", exact.num_robot_shapes()},
          {"sphere_check_us_p50", sphere_us},
          {"exact_check_us_p50", exact_us},
          {"valid_fraction", valid / (5.0 * states.size())},
          {"mesh_covers", links}};
}

}  // namespace

int main(int argc, char** argv) {
  std::string json_path;
  double excess = 0.01;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json" && i + 1 < argc) {
      json_path = argv[++i];
    } else if (a == "--excess" && i + 1 < argc) {
      excess = std::stod(argv[++i]);
    } else {
      std::cerr << "usage: hcm-bench-mesh_arm [--excess M] [--json PATH]\n";
      return 2;
    }
  }
  const nlohmann::json rows = {
      Measure("ur5e_vacuum (primitives)", kSource + "/datasets/robots/ur5e_vacuum.urdf", excess),
      Measure("hcm_mesh_arm (meshes)", kSource + "/tests/data/robot/hcm_mesh_arm/mesh_arm.urdf", excess)};
  std::cout << std::fixed << std::setprecision(2)
            << "| robot | load s | spheres | exact shapes | sphere check µs | exact check µs "
               "|\n|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    std::cout << "| " << r["robot"].get<std::string>() << " | " << r["load_s_p50"].get<double>() << " | "
              << r["spheres"] << " | " << r["exact_shapes"] << " | " << r["sphere_check_us_p50"].get<double>()
              << " | " << r["exact_check_us_p50"].get<double>() << " |\n";
  }
  std::cout << "\n| link | mesh | faces | spheres | reach beyond mesh mm | volume ratio | cover ms |\n"
               "|---|---|---|---|---|---|---|\n";
  for (const auto& c : rows[1]["mesh_covers"]) {
    std::cout << "| " << c["link"].get<std::string>() << " | " << c["mesh"].get<std::string>() << " | "
              << c["faces"] << " | " << c["spheres"] << " | " << c["max_excess_mm"].get<double>() << " | "
              << c["volume_ratio"].get<double>() << " | " << c["cover_ms"].get<double>() << " |\n";
  }
  if (!json_path.empty()) {
    std::ofstream(json_path) << nlohmann::json{{"max_excess", excess}, {"robots", rows}}.dump(1) << "\n";
  }
  return 0;
}
