// hcm-bench-planning_world: the planning world's exact and sensed parts.
//   hcm-bench-planning_world [--mbm DIR] [--limit N] [--json PATH]
// 1. ExactValidator (FCL) on the trajectories the MotionPlanner returns for MotionBenchMaker problems (Panda
//    and UR5, the first N of every family): validation time with and without the motion-bound
//    certification, the share of samples that needed FCL queries, against the sphere model's 1 kHz
//    validation of the same trajectory; and on the UR5e (capsule/cylinder collision shapes) in a scene with
//    a mesh obstacle.
// 2. SensedOccupancy: insertion of one WS-like scan (a box obstacle's surface points and two person
//    capsules, from a sensor 2 m away, ray clearing on) and turning the map into obstacles.
// 3. DistanceField: full build over a cell-sized volume at 2 cm and 1 cm, the incremental update when a
//    10 cm sensed obstacle appears and when it vanishes, and one distance+gradient query.
// Prints a Markdown table; --json writes the numbers. All times are wall-clock on this machine.
#include <chrono>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>

#include "../bench_stats.hpp"
#include "bench_cli.hpp"
#include "hcm/geometry/primitives.hpp"
#include "hcm/planning/distance_field.hpp"
#include "hcm/planning/exact_validator.hpp"
#include "hcm/planning/mbm_problem.hpp"
#include "hcm/planning/motion_planner.hpp"
#include "hcm/planning/sensed_occupancy.hpp"
#include "hcm/planning/validation.hpp"

namespace {

using namespace hcm;
using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a) { return std::chrono::duration<double, std::milli>(Clock::now() - a).count(); }

planning::KinematicLimits Limits(const robot::RobotModel& model, double acc, double jerk) {
  return planning::LimitsFromModel(model, Eigen::VectorXd::Constant(model.dof(), acc),
                                   Eigen::VectorXd::Constant(model.dof(), jerk));
}

struct ExactRow {
  std::vector<double> exact_ms, exact_cpu_ms, dense_ms, sphere_ms, computed_share, query_share, clearance_mm;
  int trajectories = 0, rejected = 0;
};

void ValidateOne(const planning::ExactValidator& exact, const planning::SphereChecker& spheres,
                 const robot::RobotModel& model, const planning::KinematicLimits& limits,
                 const planning::Trajectory& t, double margin, ExactRow* row) {
  planning::ExactValidationOptions o = planning::ExactValidationOptions::AfterSphereValidation(
      margin, planning::SpeedBoundAfterValidation(limits));
  auto t0 = Clock::now();
  const double c0 = bench::ThreadCpuSeconds();
  const planning::ExactValidationReport r = exact.Validate(t, o);
  row->exact_cpu_ms.push_back((bench::ThreadCpuSeconds() - c0) * 1e3);
  row->exact_ms.push_back(Ms(t0));
  o.certify_by_motion_bound = false;
  t0 = Clock::now();
  exact.Validate(t, o);
  row->dense_ms.push_back(Ms(t0));
  t0 = Clock::now();
  planning::ValidateTrajectory(t, spheres, limits, model.PositionMin(), model.PositionMax());
  row->sphere_ms.push_back(Ms(t0));
  row->computed_share.push_back(static_cast<double>(r.computed_samples) / std::max(1, r.samples));
  row->query_share.push_back(static_cast<double>(r.shape_queries) /
                             std::max(1, r.samples * exact.num_robot_shapes()));
  row->clearance_mm.push_back(r.min_world_clearance * 1e3);
  ++row->trajectories;
  if (!r.valid()) ++row->rejected;
}

nlohmann::json Summary(const std::string& name, const ExactRow& row) {
  using bench::Percentile;
  return {{"set", name},
          {"trajectories", row.trajectories},
          {"rejected", row.rejected},
          {"exact_ms_p50", Percentile(row.exact_ms, 0.5)},
          {"exact_ms_p95", Percentile(row.exact_ms, 0.95)},
          {"exact_cpu_ms_p50", Percentile(row.exact_cpu_ms, 0.5)},
          {"exact_cpu_ms_p95", Percentile(row.exact_cpu_ms, 0.95)},
          {"exact_every_sample_ms_p50", Percentile(row.dense_ms, 0.5)},
          {"sphere_validation_ms_p50", Percentile(row.sphere_ms, 0.5)},
          {"computed_share_p50", Percentile(row.computed_share, 0.5)},
          {"shape_query_share_p50", Percentile(row.query_share, 0.5)},
          {"exact_min_clearance_mm_p5", Percentile(row.clearance_mm, 0.05)}};
}

ExactRow MbmExact(const std::string& mbm, const std::string& robot_name, int limit) {
  const planning::MbmRobot robot = planning::LoadMbmRobot(mbm, robot_name);
  Eigen::VectorXd acc(robot.model.dof()), jerk(robot.model.dof());
  acc.setConstant(15.0);
  jerk.setConstant(5000.0);
  const planning::KinematicLimits limits = planning::LimitsFromModel(robot.model, acc, jerk);
  planning::PlannerConfig config;
  config.exact_validation = false;  // validated here, timed separately
  planning::MotionPlanner planner(robot.model, robot.disabled_pairs, limits, config);
  planning::ExactValidator exact(robot.model, robot.disabled_pairs);
  ExactRow row;
  for (const std::string& family : planning::ListMbmFamilies(mbm, robot_name)) {
    const auto files = planning::ListMbmFamily(family);
    for (int i = 0; i < std::min<int>(limit, static_cast<int>(files.size())); ++i) {
      const planning::MbmProblem p =
          planning::LoadMbmProblem(files[i].request_path, files[i].scene_path, robot.model);
      planner.SetWorld(p.world);
      const planning::PlanOutcome out = planner.Plan(p.start, p.goal, planning::PlanMethod::kHcm, 2.0);
      if (!out.ok()) continue;
      exact.SetWorld(p.world);
      ValidateOne(exact, planner.validation_checker(), robot.model, limits, *out.trajectory,
                  out.clearance_margin, &row);
    }
  }
  return row;
}

// UR5e with capsule/cylinder collision shapes, a table, a post and an L-bracket mesh obstacle (with its
// bounding-box proxy): random straight joint motions that the planner validates.
ExactRow Ur5eExact(int count) {
  const robot::RobotModel model =
      robot::RobotModel::FromUrdfFile(std::string(HCM_SOURCE_DIR) + "/datasets/robots/ur5e_vacuum.urdf");
  const auto disabled = robot::DisabledCollisionPairs(model, {});
  const planning::KinematicLimits limits = Limits(model, 3.0, 30.0);
  planning::CollisionWorld world;
  world.Add(planning::Primitive::Box("table", Eigen::Isometry3d(Eigen::Translation3d(0.5, 0.0, -0.03)),
                                     Eigen::Vector3d(0.8, 1.4, 0.05)));
  world.Add(planning::Primitive::Cylinder("post", Eigen::Isometry3d(Eigen::Translation3d(0.45, 0.45, 0.3)),
                                          0.04, 0.6));
  world.AddMesh({"bracket", Eigen::Isometry3d(Eigen::Translation3d(0.35, -0.45, 0.0)),
                 std::make_shared<geometry::TriangleMesh>(geometry::MakeLBracket(0.3, 0.4, 0.3, 0.01))});
  planning::PlannerConfig config;
  config.exact_validation = false;
  planning::MotionPlanner planner(model, disabled, limits, config);
  planner.SetWorld(world);
  planning::ExactValidator exact(model, disabled);
  exact.SetWorld(world);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ExactRow row;
  Eigen::VectorXd home(6);
  home << 0.0, -1.6, 1.6, -1.57, -1.57, 0.0;
  for (int attempt = 0; attempt < 20 * count && row.trajectories < count; ++attempt) {
    Eigen::VectorXd a = home, b = home;
    for (int i = 0; i < 6; ++i) {
      a[i] += 0.8 * u(rng);
      b[i] += 0.8 * u(rng);
    }
    const planning::PlanOutcome out = planner.Plan(a, b, planning::PlanMethod::kHcm, 1.0);
    if (!out.ok()) continue;
    ValidateOne(exact, planner.validation_checker(), model, limits, *out.trajectory, out.clearance_margin,
                &row);
  }
  return row;
}

nlohmann::json Occupancy() {
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // Points: a 0.3 m box's surface (300), two person capsules (32 each), noise-free; sensor at (2, 0, 2).
  auto scan = [&]() {
    std::vector<Eigen::Vector3d> pts;
    for (int i = 0; i < 300; ++i) {
      Eigen::Vector3d p(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
      const int axis = i % 3;
      p[axis] = p[axis] > 0 ? 0.5 : -0.5;
      pts.push_back(Eigen::Vector3d(0.6, 0.2, 0.15) + 0.3 * p);
    }
    for (const Eigen::Vector3d& c : {Eigen::Vector3d(1.2, -0.6, 0.9), Eigen::Vector3d(1.0, 0.9, 0.9)})
      for (int i = 0; i < 32; ++i) {
        Eigen::Vector3d d(n(rng), n(rng), 0.0);
        pts.push_back(c + 0.2 * d.normalized() + Eigen::Vector3d(0, 0, 0.8 * (u(rng) - 0.5)));
      }
    return pts;
  };
  planning::SensedOccupancy occ;
  std::vector<double> insert_ms, obstacles_ms;
  int boxes = 0;
  for (int k = 0; k < 200; ++k) {
    const auto pts = scan();
    auto t0 = Clock::now();
    occ.Insert(pts, Eigen::Vector3d(2.0, 0.0, 2.0), k / 30.0);
    insert_ms.push_back(Ms(t0));
    t0 = Clock::now();
    boxes = occ.Obstacles(k / 30.0).size();
    obstacles_ms.push_back(Ms(t0));
  }
  return {{"points_per_scan", 364},
          {"insert_ms_p50", bench::Percentile(insert_ms, 0.5)},
          {"insert_ms_p95", bench::Percentile(insert_ms, 0.95)},
          {"obstacles_ms_p50", bench::Percentile(obstacles_ms, 0.5)},
          {"boxes", boxes}};
}

nlohmann::json Field(double resolution) {
  planning::DistanceFieldOptions o;
  o.bounds = Eigen::AlignedBox3d(Eigen::Vector3d(-0.5, -1.0, -0.1), Eigen::Vector3d(1.3, 1.0, 1.2));
  o.resolution = resolution;
  planning::CollisionWorld world;
  world.Add(planning::Primitive::Box("table", Eigen::Isometry3d(Eigen::Translation3d(0.4, 0.0, -0.03)),
                                     Eigen::Vector3d(1.6, 1.8, 0.05)));
  world.Add(planning::Primitive::Box("bin floor", Eigen::Isometry3d(Eigen::Translation3d(0.5, 0.3, 0.01)),
                                     Eigen::Vector3d(0.4, 0.3, 0.02)));
  world.Add(planning::Primitive::Cylinder("post", Eigen::Isometry3d(Eigen::Translation3d(0.45, -0.45, 0.3)),
                                          0.04, 0.6));
  auto t0 = Clock::now();
  planning::DistanceField field(o);
  const planning::FieldUpdate built = field.SetStatic(world);
  const double build_ms = Ms(t0);
  std::vector<double> appear_ms, vanish_ms;
  int appear_cells = 0;
  for (int k = 0; k < 10; ++k) {
    std::vector<planning::OccupiedCell> cube;
    const Eigen::Vector3d c(0.3 + 0.05 * k, -0.2, 0.4);
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        for (int l = 0; l < 2; ++l) cube.push_back({c + 0.05 * Eigen::Vector3d(i, j, l), 0.05});
    const planning::FieldUpdate a = field.SetSensed(cube);
    appear_ms.push_back(a.seconds * 1e3);
    appear_cells = a.cells_added;
    vanish_ms.push_back(field.SetSensed({}).seconds * 1e3);
  }
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int queries = 200000;
  double sink = 0.0;
  t0 = Clock::now();
  Eigen::Vector3d g;
  for (int k = 0; k < queries; ++k)
    sink += field.Distance(Eigen::Vector3d(-0.5 + 1.8 * u(rng), -1.0 + 2.0 * u(rng), 1.3 * u(rng)), &g);
  const double query_us = Ms(t0) * 1e3 / queries;
  const Eigen::Vector3i size = field.grid_size();
  return {{"resolution_m", resolution},
          {"cells", static_cast<double>(size.x()) * size.y() * size.z()},
          {"static_cells", built.cells_added},
          {"build_ms", build_ms},
          {"appear_10cm_ms_p50", bench::Percentile(appear_ms, 0.5)},
          {"appear_cells", appear_cells},
          {"vanish_10cm_ms_p50", bench::Percentile(vanish_ms, 0.5)},
          {"query_us", query_us},
          {"checksum", sink}};
}

int RunBenchmark(const std::string& mbm, int limit, const std::string& json_path) {
  nlohmann::json exact = nlohmann::json::array();
  exact.push_back(Summary("mbm-panda", MbmExact(mbm, "panda", limit)));
  exact.push_back(Summary("mbm-ur5", MbmExact(mbm, "ur5", limit)));
  exact.push_back(Summary("ur5e-capsules+mesh", Ur5eExact(4 * limit)));
  const nlohmann::json occupancy = Occupancy();
  const nlohmann::json field = nlohmann::json::array({Field(0.02), Field(0.01)});
  const nlohmann::json out = {
      {"exact_validation", exact}, {"sensed_occupancy", occupancy}, {"distance_field", field}};

  std::cout
      << "| exact validation set | trajectories | rejected | FCL ms p50 / p95 | FCL CPU ms p50 / p95 | "
         "every-sample ms p50 | "
         "sphere validation ms p50 | samples queried p50 | shape queries p50 (of shapes x samples) | exact "
         "clearance p5 mm |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : exact)
    std::cout << "| " << r["set"].get<std::string>() << " | " << r["trajectories"] << " | " << r["rejected"]
              << " | " << r["exact_ms_p50"].get<double>() << " / " << r["exact_ms_p95"].get<double>() << " | "
              << r["exact_cpu_ms_p50"].get<double>() << " / " << r["exact_cpu_ms_p95"].get<double>() << " | "
              << r["exact_every_sample_ms_p50"].get<double>() << " | "
              << r["sphere_validation_ms_p50"].get<double>() << " | " << r["computed_share_p50"].get<double>()
              << " | " << r["shape_query_share_p50"].get<double>() << " | "
              << r["exact_min_clearance_mm_p5"].get<double>() << " |\n";
  std::cout
      << "\n| sensed occupancy | insert ms p50 / p95 | obstacles ms p50 | boxes |\n|---|---|---|---|\n| "
      << occupancy["points_per_scan"] << " points, rays on | " << occupancy["insert_ms_p50"].get<double>()
      << " / " << occupancy["insert_ms_p95"].get<double>() << " | "
      << occupancy["obstacles_ms_p50"].get<double>() << " | " << occupancy["boxes"] << " |\n";
  std::cout << "\n| distance field | cells | build ms | 10 cm appears ms | vanishes ms | query µs |\n"
               "|---|---|---|---|---|---|\n";
  for (const auto& f : field)
    std::cout << "| " << f["resolution_m"].get<double>() * 100 << " cm | " << f["cells"].get<double>()
              << " | " << f["build_ms"].get<double>() << " | " << f["appear_10cm_ms_p50"].get<double>()
              << " | " << f["vanish_10cm_ms_p50"].get<double>() << " | " << f["query_us"].get<double>()
              << " |\n";
  if (!json_path.empty()) std::ofstream(json_path) << out.dump(1) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string mbm = HCM_DEFAULT_MBM_DIR, json_path;
  int limit = 10;
  CLI::App app{
      "The planning world's exact and sensed parts: FCL validation, OctoMap occupancy, the distance "
      "field.",
      "hcm-bench-planning_world"};
  app.add_option("--mbm", mbm, "MBM root")->capture_default_str();
  app.add_option("--limit", limit, "first N problems of every family")
      ->check(hcm::bench::Positive())
      ->capture_default_str();
  app.add_option("--json", json_path, "write the results as JSON");
  if (const auto rc = hcm::bench::ParseCommandLine(app, argc, argv)) return *rc;
  return hcm::bench::RunReportingErrors("hcm-bench-planning_world",
                                        [&] { return RunBenchmark(mbm, limit, json_path); });
}
