// Shared by the MotionBenchMaker benchmarks (hcm-bench-planning, hcm-bench-timing): the robots' limits
// (percentiles and thread CPU time come from bench_stats.hpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <ctime>
#include <string>
#include <vector>

#include "../bench_stats.hpp"
#include "hcm/planning/trajectory.hpp"

namespace hcm::bench {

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

}  // namespace hcm::bench
