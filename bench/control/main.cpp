// hcm-bench-control: time of one control tick (ArmController::Tick = arbiter + trajectory follower +
// supervision + computed torque) on the UR5e and the Panda, in a closed loop with an RK4 plant (the plant is
// outside the timed region). The override goes through safe -> caution -> warning -> danger -> safe.
//
// Usage: hcm-bench-control [--json PATH] [--ticks N]
// Writes {"rows": [{"robot": "ur5e", "tick_us_p50": ..., "tick_us_p99": ..., ...}, ...]} and prints a table.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "bench_cli.hpp"
#include "hcm/control/arm_controller.hpp"
#include "hcm/robot/dynamics.hpp"
#include "hcm/robot/model.hpp"

namespace {

using hcm::control::AreaCategory;

struct Row {
  std::string robot;
  int dof = 0;
  long ticks = 0;
  double p50 = 0, p99 = 0, max = 0, mean = 0;
};

// A rest-to-rest curved joint path (7th-order smoothstep blend), sampled at 1 kHz.
hcm::control::JointTrajectory MakePath(const Eigen::VectorXd& q0, const Eigen::VectorXd& delta,
                                       const Eigen::VectorXd& bow, double T) {
  const int n = static_cast<int>(std::lround(T / 1e-3)) + 1;
  const int dof = static_cast<int>(q0.size());
  hcm::control::JointTrajectory t;
  t.dt = 1e-3;
  t.positions.resize(dof, n);
  t.velocities.resize(dof, n);
  t.accelerations.resize(dof, n);
  for (int i = 0; i < n; ++i) {
    const double u = std::min(1.0, i * 1e-3 / T);
    const double u2 = u * u, u3 = u2 * u, u4 = u3 * u, u5 = u4 * u, u6 = u5 * u, u7 = u6 * u;
    const double p = 35 * u4 - 84 * u5 + 70 * u6 - 20 * u7;
    const double p1 = (140 * u3 - 420 * u4 + 420 * u5 - 140 * u6) / T;
    const double p2 = (420 * u2 - 1680 * u3 + 2100 * u4 - 840 * u5) / (T * T);
    const double r = 4 * (p - p * p), r1 = 4 * p1 * (1 - 2 * p), r2 = 4 * (p2 * (1 - 2 * p) - 2 * p1 * p1);
    t.positions.col(i) = q0 + delta * p + bow * r;
    t.velocities.col(i) = delta * p1 + bow * r1;
    t.accelerations.col(i) = delta * p2 + bow * r2;
  }
  return t;
}

Row Bench(const std::string& name, long ticks) {
  const hcm::robot::RobotModel model = hcm::robot::RobotModel::FromUrdfFile(
      std::string(HCM_SOURCE_DIR) + "/datasets/robots/" + name + ".urdf");
  const int dof = model.dof();
  Eigen::VectorXd q0(dof), delta(dof), bow(dof);
  if (name == "panda") {
    q0 << 0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8;
    delta << 0.9, 0.6, -0.5, 0.5, 0.7, -0.5, 0.8;
    bow << 0.2, -0.15, 0.2, 0.1, -0.2, 0.15, 0.2;
  } else {
    q0 << 0.0, -1.2, 1.4, -1.6, -1.5, 0.0;
    delta << 1.0, 0.5, -0.6, 0.6, 0.8, -0.8;
    bow << 0.2, -0.15, 0.2, 0.1, -0.2, 0.15;
  }
  hcm::control::ArmController controller(model, hcm::control::ControllerConfig{});
  hcm::robot::RobotData plant(model);
  Eigen::VectorXd q = q0, qd = Eigen::VectorXd::Zero(dof), tau(dof), qdd(dof);
  controller.Tick(q, qd, 0.0);
  const double T = 6.0;
  controller.SetTrajectory(MakePath(q0, delta, bow, T));
  std::vector<double> us;
  us.reserve(ticks);
  double t = 0.0;
  const Eigen::VectorXd q_start = q0;
  for (long i = 1; i <= ticks; ++i) {
    t = i * 1e-3;
    const double phase = std::fmod(t, 10.0);
    AreaCategory c = AreaCategory::kSafe;
    if (phase > 3.0 && phase < 3.5) c = AreaCategory::kCaution;
    if (phase >= 3.5 && phase < 4.0) c = AreaCategory::kWarning;
    if (phase >= 4.0 && phase < 4.5) c = AreaCategory::kDanger;
    if (i % 10 == 0) controller.OnSurroundingReport(c, t);
    const auto t0 = std::chrono::steady_clock::now();
    tau = controller.Tick(q, qd, t).tau;
    const auto t1 = std::chrono::steady_clock::now();
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    // Plant: semi-implicit Euler is enough to keep the loop realistic here (accuracy is the tests' job).
    qdd = hcm::robot::Aba(model, plant, q, qd, tau);
    qd += 1e-3 * qdd;
    q += 1e-3 * qd;
    if (controller.reference().finished) {
      // Go back along the reverse path so the arm keeps moving for the whole run.
      const Eigen::VectorXd here = controller.reference().q;
      const bool forward = (here - q_start).norm() < 1e-9;
      controller.SetTrajectory(MakePath(here, forward ? delta : -delta, forward ? bow : -bow, T));
    }
  }
  std::vector<double> sorted = us;
  std::sort(sorted.begin(), sorted.end());
  Row row;
  row.robot = name;
  row.dof = dof;
  row.ticks = ticks;
  row.p50 = sorted[sorted.size() / 2];
  row.p99 = sorted[static_cast<size_t>(0.99 * (sorted.size() - 1))];
  row.max = sorted.back();
  if (std::getenv("HCM_BENCH_DEBUG")) {
    for (size_t i = 0; i < us.size(); ++i) {
      if (us[i] > 50.0) std::fprintf(stderr, "%s: tick %zu took %.1f us\n", name.c_str(), i + 1, us[i]);
    }
  }
  double sum = 0.0;
  for (double v : us) sum += v;
  row.mean = sum / us.size();
  if (controller.fault().active())
    std::cerr << name << ": fault during the run: " << controller.fault().message << "\n";
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  std::string json_path;
  long ticks = 30000;
  CLI::App app{
      "Time of one control tick (arbiter, follower, supervision, computed torque) on the UR5e and the "
      "Panda.",
      "hcm-bench-control"};
  app.add_option("--ticks", ticks, "ticks per robot")
      ->check(hcm::bench::Number(100, 1e8))
      ->capture_default_str();
  app.add_option("--json", json_path, "write the results as JSON");
  if (const auto rc = hcm::bench::ParseCommandLine(app, argc, argv)) return *rc;
  std::vector<Row> rows;
  for (const char* name : {"ur5e", "panda"}) rows.push_back(Bench(name, ticks));
  std::printf("%-6s %4s %8s %12s %12s %12s %12s\n", "robot", "dof", "ticks", "p50 [us]", "p99 [us]",
              "mean [us]", "max [us]");
  for (const Row& r : rows) {
    std::printf("%-6s %4d %8ld %12.3f %12.3f %12.3f %12.3f\n", r.robot.c_str(), r.dof, r.ticks, r.p50, r.p99,
                r.mean, r.max);
  }
  std::printf("target: p99 <= 10 us per tick (follower + computed torque)\n");
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    if (!out) {
      std::cerr << "cannot write " << json_path << "\n";
      return 1;
    }
    out << "{\"rows\": [";
    for (size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      out << (i ? ", " : "") << "{\"robot\": \"" << r.robot << "\", \"dof\": " << r.dof
          << ", \"ticks\": " << r.ticks << ", \"tick_us_p50\": " << r.p50 << ", \"tick_us_p99\": " << r.p99
          << ", \"tick_us_mean\": " << r.mean << ", \"tick_us_max\": " << r.max << "}";
    }
    out << "]}\n";
  }
  return 0;
}
