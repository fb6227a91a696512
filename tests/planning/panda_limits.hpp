// Test helper shared by the planning tests: the MotionBenchMaker data and the Panda's kinematic limits.
#pragma once

#include <Eigen/Core>
#include <string>

#include "hcm/planning/trajectory.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::planning::test {

inline const std::string kMbm = std::string(HCM_SOURCE_DIR) + "/datasets/benchmarks/mbm";

// Velocities from the model (its URDF); acceleration and jerk from the Franka datasheet (rad/s², rad/s³).
inline KinematicLimits PandaLimits(const robot::RobotModel& model) {
  Eigen::VectorXd acc(7), jerk(7);
  acc << 15, 7.5, 10, 12.5, 15, 20, 20;
  jerk << 7500, 3750, 5000, 6250, 7500, 10000, 10000;
  return LimitsFromModel(model, acc, jerk);
}

}  // namespace hcm::planning::test
