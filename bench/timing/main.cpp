// hcm-bench-timing: durations of the same planned paths timed by PolylineTrajectory (rest at every waypoint)
// and by TimeOptimalTrajectory (blended corners + TOPP, jerk-filtered), on MotionBenchMaker problems.
//
//   hcm-bench-timing --robot panda|ur5 [--problems DIR] [--limit N] [--time-limit S] [--deviation RAD]
//                    [--json PATH]
//   hcm-bench-timing --headroom URDF [--json PATH]     (torque headroom at rest, see TorqueHeadroom)
//
// For every valid problem: OMPL RRTConnect + PathSimplifier on the planner's checker (the path the
// MotionPlanner falls back to), then on that path: the polyline's duration, the blended timing accepted by
// the same rule as the MotionPlanner (blended path collision-free under the search checker at the
// edge resolution, the deviation halved up to 4 times; else the polyline), whether it passes the 1 kHz
// validation (limits and the validation margin), the blended timing without jerk limits (TOPP only) and the
// jerk-limited per-joint lower bound. Times are thread CPU time of the timing call (TimeOptimalTrajectory
// construction + accept checks). Prints a Markdown table and writes JSON.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "../planning/mbm_bench.hpp"
#include "bench_cli.hpp"
#include "hcm/planning/mbm_problem.hpp"
#include "hcm/planning/motion_planner.hpp"
#include "hcm/planning/time_optimal.hpp"
#include "hcm/planning/validation.hpp"
#include "hcm/robot/dynamics.hpp"

namespace {

namespace pl = hcm::planning;
using hcm::bench::Percentile;
using hcm::bench::ThreadCpuSeconds;

// Torque headroom of a robot at rest, for choosing its acceleration limits: over `samples` uniformly random
// configurations (joint range clamped to ±π), the largest acceleration each joint can do alone, and all
// joints together at one |a| with the worst signs, within torque_margin × effort after gravity (a_i = min_j
// (m e_j - |g_j|) / |M_ji|; a_all = min_j (m e_j - |g_j|) / Σ_i |M_ji|), and the jerk all joints can do
// together within torque_margin × the torque-rate limit (M q''' only, at rest). Prints and returns JSON.
nlohmann::json TorqueHeadroom(const std::string& urdf, double torque_margin, int samples) {
  const hcm::robot::RobotModel model = hcm::robot::RobotModel::FromUrdfFile(urdf);
  hcm::robot::RobotData data(model);
  const int n = model.dof();
  const Eigen::VectorXd effort = model.EffortLimits();
  const Eigen::VectorXd lo = model.PositionMin().cwiseMax(-M_PI), hi = model.PositionMax().cwiseMin(M_PI);
  std::mt19937 rng(7);
  std::vector<std::vector<double>> alone(n);
  std::vector<double> together, together_jerk;  // rad/s², rad/s³ (torque rate M q''' at rest)
  Eigen::VectorXd q(n);
  for (int k = 0; k < samples; ++k) {
    for (int i = 0; i < n; ++i) q[i] = std::uniform_real_distribution<double>(lo[i], hi[i])(rng);
    const Eigen::VectorXd g = hcm::robot::Gravity(model, data, q);
    const Eigen::MatrixXd M = hcm::robot::Crba(model, data, q);
    const Eigen::VectorXd budget = (torque_margin * effort - g.cwiseAbs()).cwiseMax(0.0);
    for (int i = 0; i < n; ++i) {
      double a = 1e300;
      for (int j = 0; j < n; ++j)
        if (std::abs(M(j, i)) > 1e-12) a = std::min(a, budget[j] / std::abs(M(j, i)));
      alone[i].push_back(a);
    }
    double a = 1e300, jerk = 1e300;
    for (int j = 0; j < n; ++j) {
      a = std::min(a, budget[j] / M.row(j).cwiseAbs().sum());
      const double rate = model.joints()[j].limits.effort_rate;
      if (std::isfinite(rate)) jerk = std::min(jerk, torque_margin * rate / M.row(j).cwiseAbs().sum());
    }
    together.push_back(a);
    together_jerk.push_back(jerk);
  }
  nlohmann::json out = {{"urdf", urdf}, {"torque_margin", torque_margin}, {"samples", samples}};
  std::printf(
      "\ntorque headroom at rest (%s, %d configurations, %.0f %% of effort after gravity), rad/s²:\n"
      "| joint | alone: min | alone: p5 | alone: p50 |\n|---|---|---|---|\n",
      urdf.c_str(), samples, 100.0 * torque_margin);
  for (int i = 0; i < n; ++i) {
    const std::string name = model.joints()[i].name;
    out["alone"][name] = {{"min", Percentile(alone[i], 0.0)},
                          {"p5", Percentile(alone[i], 0.05)},
                          {"p50", Percentile(alone[i], 0.5)}};
    std::printf("| %s | %.1f | %.1f | %.1f |\n", name.c_str(), Percentile(alone[i], 0.0),
                Percentile(alone[i], 0.05), Percentile(alone[i], 0.5));
  }
  out["all_joints_together"] = {{"min", Percentile(together, 0.0)},
                                {"p5", Percentile(together, 0.05)},
                                {"p50", Percentile(together, 0.5)}};
  std::printf("| all together (worst signs) | %.1f | %.1f | %.1f |\n", Percentile(together, 0.0),
              Percentile(together, 0.05), Percentile(together, 0.5));
  out["jerk_all_joints_together_from_torque_rate"] = {{"min", Percentile(together_jerk, 0.0)},
                                                      {"p5", Percentile(together_jerk, 0.05)},
                                                      {"p50", Percentile(together_jerk, 0.5)}};
  std::printf("| jerk, all together, from the torque-rate limit (rad/s³) | %.0f | %.0f | %.0f |\n",
              Percentile(together_jerk, 0.0), Percentile(together_jerk, 0.05),
              Percentile(together_jerk, 0.5));
  return out;
}

int RunBenchmark(const std::string& robot_name, const std::string& mbm_root, const std::string& json_path,
                 const std::string& headroom_urdf, int limit, double time_limit,
                 const pl::TimeOptimalOptions& options) {
  if (!headroom_urdf.empty()) {
    const nlohmann::json headroom = TorqueHeadroom(headroom_urdf, 0.8, 5000);
    if (!json_path.empty()) std::ofstream(json_path) << headroom.dump(1) << "\n";
    return 0;
  }
  std::vector<std::string> families;
  try {
    families = pl::ListMbmFamilies(mbm_root, robot_name);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("cannot read problems: ") + e.what());
  }
  const pl::MbmRobot robot = pl::LoadMbmRobot(mbm_root, robot_name);
  const pl::KinematicLimits limits = hcm::bench::MbmRobotLimits(robot.model, robot_name);
  pl::MotionPlanner planner(robot.model, robot.disabled_pairs, limits);
  const Eigen::VectorXd qmin = robot.model.PositionMin(), qmax = robot.model.PositionMax();
  pl::TimeOptimalOptions no_jerk = options;
  no_jerk.use_jerk = false;

  nlohmann::json problems = nlohmann::json::array();
  std::vector<double> ratio, ratio_nojerk, ratio_bound_poly, ratio_bound_blend, cpu_ms, dur_poly, dur_blend;
  int total = 0, valid = 0, planned = 0, multi = 0, blended = 0, validated = 0;
  for (const std::string& family_dir : families) {
    auto files = pl::ListMbmFamily(family_dir);
    if (limit > 0 && static_cast<int>(files.size()) > limit) files.resize(limit);
    for (const auto& f : files) {
      const auto p = pl::LoadMbmProblem(f.request_path, f.scene_path, robot.model);
      ++total;
      planner.SetWorld(p.world);
      if (planner.validation_checker().Clearance(p.start) < 0.0 ||
          planner.validation_checker().Clearance(p.goal) < 0.0)
        continue;
      ++valid;
      const pl::PlanOutcome out = planner.Plan(p.start, p.goal, pl::PlanMethod::kOmplRrtConnect, time_limit);
      nlohmann::json pj = {{"id", p.id}, {"planned", out.ok()}};
      if (!out.ok()) {
        problems.push_back(pj);
        continue;
      }
      ++planned;
      const std::vector<Eigen::VectorXd>& path = out.path;
      const double c0 = ThreadCpuSeconds();
      const pl::BlendedTimingResult timed =
          pl::ChooseBlendedTiming(path, limits, options, [&](const pl::TimeOptimalTrajectory& t) {
            for (const Eigen::VectorXd& q : t.SamplePath(planner.config().edge_resolution))
              if (!planner.checker().IsValid(q)) return false;
            return true;
          });
      const double cpu = (ThreadCpuSeconds() - c0) * 1e3;
      const pl::PolylineTrajectory poly(path, limits);
      const double bound = pl::JerkLimitedLowerBound(p.start, p.goal, limits);
      pj["waypoints"] = path.size();
      pj["polyline_s"] = poly.duration();
      pj["blended_s"] = timed.trajectory->duration();
      pj["blended"] = timed.blended;
      pj["timing_cpu_ms"] = cpu;
      pj["lower_bound_s"] = bound;
      if (!timed.note.empty()) pj["note"] = timed.note;
      if (path.size() > 2) {
        ++multi;
        cpu_ms.push_back(cpu);
        dur_poly.push_back(poly.duration());
        dur_blend.push_back(timed.trajectory->duration());
        ratio.push_back(timed.trajectory->duration() / poly.duration());
        if (bound > 0) {
          ratio_bound_poly.push_back(poly.duration() / bound);
          ratio_bound_blend.push_back(timed.trajectory->duration() / bound);
        }
        const pl::TimeOptimalTrajectory topp(path, limits, no_jerk);
        pj["topp_no_jerk_s"] = topp.duration();
        ratio_nojerk.push_back(topp.duration() / poly.duration());
      }
      if (timed.blended) {
        ++blended;
        pj["deviation_rad"] = timed.deviation;
        const pl::ValidationReport r =
            pl::ValidateTrajectory(*timed.trajectory, planner.validation_checker(), limits, qmin, qmax);
        pj["validation"] = r.valid ? "valid" : r.message;
        pj["max_jerk_ratio"] = r.max_jerk_ratio;
        pj["max_acceleration_ratio"] = r.max_acceleration_ratio;
        validated += r.valid;
      }
      problems.push_back(pj);
    }
    std::fprintf(stderr, "%s done (%d problems so far)\n", family_dir.c_str(), total);
  }
  nlohmann::json summary = {
      {"robot", robot_name},
      {"problems", total},
      {"valid", valid},
      {"planned", planned},
      {"multi_waypoint_paths", multi},
      {"blended_accepted", blended},
      {"blended_validated", validated},
      {"deviation_rad", options.blend.max_deviation},
      {"duration_ratio_p50", Percentile(ratio, 0.5)},
      {"duration_ratio_p95", Percentile(ratio, 0.95)},
      {"duration_ratio_max", Percentile(ratio, 1.0)},
      {"topp_no_jerk_ratio_p50", Percentile(ratio_nojerk, 0.5)},
      {"polyline_s_p50", Percentile(dur_poly, 0.5)},
      {"blended_s_p50", Percentile(dur_blend, 0.5)},
      {"polyline_over_bound_p50", Percentile(ratio_bound_poly, 0.5)},
      {"blended_over_bound_p50", Percentile(ratio_bound_blend, 0.5)},
      {"timing_cpu_ms_p50", Percentile(cpu_ms, 0.5)},
      {"timing_cpu_ms_p95", Percentile(cpu_ms, 0.95)},
      {"note",
       "ratios over the RRTConnect+simplify paths with > 2 waypoints; blended = "
       "ChooseBlendedTiming (the faster of polyline and blended, blended path checked)"}};
  std::printf(
      "| robot | paths (>2 wp) | blended accepted / validated | duration p50 s polyline → blended | ratio "
      "p50 / "
      "p95 / max | TOPP without jerk ratio p50 | ÷ lower bound p50 polyline → blended | timing CPU p50 / p95 "
      "ms "
      "|\n|---|---|---|---|---|---|---|---|\n");
  std::printf("| %s | %d | %d / %d | %.3f → %.3f | %.3f / %.3f / %.3f | %.3f | %.3f → %.3f | %.2f / %.2f |\n",
              robot_name.c_str(), multi, blended, validated, Percentile(dur_poly, 0.5),
              Percentile(dur_blend, 0.5), Percentile(ratio, 0.5), Percentile(ratio, 0.95),
              Percentile(ratio, 1.0), Percentile(ratio_nojerk, 0.5), Percentile(ratio_bound_poly, 0.5),
              Percentile(ratio_bound_blend, 0.5), Percentile(cpu_ms, 0.5), Percentile(cpu_ms, 0.95));
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << nlohmann::json{{"summary", summary}, {"problems", problems}}.dump(1) << "\n";
    if (!out) {
      std::cerr << "hcm-bench-timing: cannot write " << json_path << "\n";
      return 1;
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string robot_name = "ur5", mbm_root = HCM_DEFAULT_MBM_DIR, json_path, headroom_urdf;
  int limit = 0;
  double time_limit = 2.0;
  pl::TimeOptimalOptions options;
  options.blend.max_deviation = pl::PlannerConfig{}.blend_deviation;
  CLI::App app{
      "Durations of the same planned paths timed as a polyline and by the blended time-optimal "
      "timing, on MotionBenchMaker problems; or (--headroom) the torque headroom of a URDF.",
      "hcm-bench-timing"};
  app.add_option("--robot", robot_name, "panda or ur5")
      ->check(CLI::IsMember({"panda", "ur5"}))
      ->capture_default_str();
  app.add_option("--problems", mbm_root, "MBM root")->capture_default_str();
  app.add_option("--limit", limit, "first N problems of every family (0 = all)")
      ->check(hcm::bench::NonNegative());
  app.add_option("--time-limit", time_limit, "seconds per planning call")
      ->check(hcm::bench::Positive())
      ->capture_default_str();
  app.add_option("--deviation", options.blend.max_deviation, "blend deviation (rad)")
      ->check(hcm::bench::Positive())
      ->capture_default_str();
  app.add_option("--headroom", headroom_urdf, "print the torque headroom of this URDF instead");
  app.add_option("--json", json_path, "write the results as JSON");
  if (const auto rc = hcm::bench::ParseCommandLine(app, argc, argv)) return *rc;
  return hcm::bench::RunReportingErrors("hcm-bench-timing", [&] {
    return RunBenchmark(robot_name, mbm_root, json_path, headroom_urdf, limit, time_limit, options);
  });
}
