// Shared by the MotionBenchMaker benchmarks (hcm-bench-planning, hcm-bench-timing): limits, percentiles,
// thread CPU time.
#pragma once

#include <algorithm>
#include <cmath>
#include <ctime>
#include <string>
#include <vector>

#include "hcm/planning/trajectory.hpp"

namespace hcm::bench {

inline double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double idx = p / 100.0 * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(idx)), hi = static_cast<size_t>(std::ceil(idx));
  return v[lo] + (v[hi] - v[lo]) * (idx - lo);
}

// Joint acceleration and jerk limits the URDFs lack. Panda: the Franka datasheet. UR5: our assumption
// (UR publishes none): 15 rad/s², 5000 rad/s³. Velocities come from the URDF.
inline planning::KinematicLimits MbmRobotLimits(const robot::RobotModel& model, const std::string& robot) {
  Eigen::VectorXd acc(model.dof()), jerk(model.dof());
  if (robot == "panda") {
    acc << 15, 7.5, 10, 12.5, 15, 20, 20;
    jerk << 7500, 3750, 5000, 6250, 7500, 10000, 10000;
  } else {
    acc.setConstant(15.0);
    jerk.setConstant(5000.0);
  }
  return planning::LimitsFromModel(model, acc, jerk);
}

// CPU time of this thread: the machine is shared, so wall-clock times include time spent waiting for a core.
inline double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

}  // namespace hcm::bench
