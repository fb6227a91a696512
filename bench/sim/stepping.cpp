#include "stepping.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "../bench_stats.hpp"
#include "hcm/hw_sim/world.hpp"
#include "hcm/robot/dynamics.hpp"

namespace hcm::bench {
namespace {}  // namespace

SteppingResult RunDefaultCellStepping(double seconds) {
  using Clock = std::chrono::steady_clock;
  const hw_sim::CellConfig cell = hw_sim::LoadDefaultCell();
  hw_sim::World world(cell);
  const robot::RobotModel& model = world.nominal_model();
  robot::RobotData data(model);
  const int n = model.dof();
  const Eigen::VectorXd q0 = Eigen::Map<const Eigen::VectorXd>(cell.robot.initial_q.data(), n);
  interface::JointState state;
  state.position.setZero(n);
  state.velocity.setZero(n);
  state.effort.setZero(n);
  Eigen::VectorXd q_ref(n), qd_ref(n), tau(n), v(n);
  interface::ArmHardware& arm = world.arm();
  SteppingResult r;
  auto sub = world.surrounding().Subscribe([&](const auto&, double) { ++r.surrounding_messages; });
  hw_sim::DepthFrame frame;

  r.steps = std::lround(seconds / world.dt());
  const long steps_per_capture = std::lround(1.0 / world.dt());
  std::vector<double> step_us, control_us, capture_ms;
  step_us.reserve(r.steps);
  control_us.reserve(r.steps);
  const double wn = 30.0;
  const auto start = Clock::now();
  for (long k = 0; k < r.steps; ++k) {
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
    tau.noalias() = robot::Crba(model, data, state.position) * v;
    tau += robot::NonlinearEffects(model, data, state.position, state.velocity);
    arm.CommandTorque(tau);
    const auto t2 = Clock::now();
    step_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    control_us.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count());
    if ((k + 1) % steps_per_capture == 0) {
      for (std::size_t c = 0; c < world.num_cameras(); ++c) {
        const auto c0 = Clock::now();
        world.Capture(c, &frame);
        capture_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - c0).count());
        ++r.captures;
      }
    }
  }
  r.wall_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  r.sim_seconds = seconds;
  r.real_time_factor = seconds / r.wall_seconds;
  r.step_us_p50 = Percentile(step_us, 0.5);
  r.step_us_p95 = Percentile(step_us, 0.95);
  r.controller_us_p50 = Percentile(control_us, 0.5);
  r.capture_ms_p50 = Percentile(capture_ms, 0.5);
  r.torque_clips = world.arm().counters().torque_clip_count;
  return r;
}

}  // namespace hcm::bench
