// hcm-bench-sim_step: stepping rate of the simulated cell (no cameras; see bench/sim for those).
//
// The default cell (UR5e + vacuum cup, 12 parts, one person walking in from 2 s to 18 s, surrounding and WS
// sensors at 30 Hz) driven through the ArmHardware port by a computed-torque PD controller (written here on
// the nominal model) tracking a slow joint-space sinusoid, for --seconds of simulated time on one thread.
//
// Usage: hcm-bench-sim_step [--json PATH] [--seconds S]
// Writes {"real_time_factor", "step_us_p50", "step_us_p95", "controller_us_p50", "sim_seconds", "steps"}:
// real_time_factor = simulated seconds / wall seconds of the whole loop (world steps + controller);
// step_us_* = wall time of one AwaitNextCycle (one world step: arm RK4, gripper, people, sensors).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "hcm/hw_sim/world.hpp"
#include "hcm/robot/dynamics.hpp"

namespace {

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  std::string json_path;
  double seconds = 20.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json" && i + 1 < argc) {
      json_path = argv[++i];
    } else if (a == "--seconds" && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else {
      std::cerr << "usage: hcm-bench-sim_step [--json PATH] [--seconds S]\n";
      return 2;
    }
  }
  using Clock = std::chrono::steady_clock;
  const hcm::hw_sim::CellConfig cell = hcm::hw_sim::LoadDefaultCell();
  hcm::hw_sim::World world(cell);
  const hcm::robot::RobotModel& model = world.nominal_model();
  hcm::robot::RobotData data(model);
  const int n = model.dof();
  const Eigen::VectorXd q0 = Eigen::Map<const Eigen::VectorXd>(cell.robot.initial_q.data(), n);
  hcm::interface::JointState state;
  state.position.setZero(n);
  state.velocity.setZero(n);
  state.effort.setZero(n);
  Eigen::VectorXd q_ref(n), qd_ref(n), tau(n), v(n);
  hcm::interface::ArmHardware& arm = world.arm();
  std::size_t surrounding_messages = 0;
  auto sub = world.surrounding().Subscribe([&](const auto&, double) { ++surrounding_messages; });

  const long steps = std::lround(seconds / world.dt());
  std::vector<double> step_us, control_us;
  step_us.reserve(steps);
  control_us.reserve(steps);
  const double wn = 30.0;
  const auto start = Clock::now();
  for (long k = 0; k < steps; ++k) {
    const auto t0 = Clock::now();
    arm.AwaitNextCycle();
    const auto t1 = Clock::now();
    arm.Read(state);
    const double t = state.stamp_s;
    for (int i = 0; i < n; ++i) {
      q_ref(i) = q0(i) + 0.2 * (std::sin(0.5 * t + i) - std::sin(i));  // starts at q0
      qd_ref(i) = 0.1 * std::cos(0.5 * t + i);
    }
    v = wn * wn * (q_ref - state.position) + 2.0 * wn * (qd_ref - state.velocity);
    tau.noalias() = hcm::robot::Crba(model, data, state.position) * v;
    tau += hcm::robot::NonlinearEffects(model, data, state.position, state.velocity);
    arm.CommandTorque(tau);
    const auto t2 = Clock::now();
    step_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    control_us.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count());
  }
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  const double rtf = seconds / wall;
  const double p50 = Percentile(step_us, 0.5), p95 = Percentile(step_us, 0.95),
               c50 = Percentile(control_us, 0.5);
  std::cout << "sim_step: default cell, " << seconds << " s simulated (" << steps << " steps), " << wall
            << " s wall\n"
            << "  real_time_factor   " << rtf << "\n"
            << "  step_us_p50        " << p50 << "\n"
            << "  step_us_p95        " << p95 << "\n"
            << "  controller_us_p50  " << c50 << "\n"
            << "  surrounding msgs   " << surrounding_messages << "\n"
            << "  torque clips       " << world.arm().counters().torque_clip_count << " (rate "
            << world.arm().counters().rate_clip_count << ")\n";
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    if (!out) {
      std::cerr << "cannot write " << json_path << "\n";
      return 1;
    }
    out << "{\"real_time_factor\": " << rtf << ", \"step_us_p50\": " << p50 << ", \"step_us_p95\": " << p95
        << ", \"controller_us_p50\": " << c50 << ", \"sim_seconds\": " << seconds << ", \"steps\": " << steps
        << "}\n";
  }
  return 0;
}
