// Shared by the robot tests: where the shipped descriptions live and random joint states within limits.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "hcm/robot/model.hpp"

namespace hcm::robot::testing {

inline const std::string kRobots = std::string(HCM_SOURCE_DIR) + "/datasets/robots/";

// A uniformly random configuration within the joint limits, clipped to [-π, π] for unbounded joints.
inline Eigen::VectorXd RandomQ(const RobotModel& model, std::mt19937& rng) {
  Eigen::VectorXd q(model.dof());
  for (int i = 0; i < model.dof(); ++i) {
    const double lo = std::max(model.joints()[i].limits.position_min, -M_PI);
    const double hi = std::min(model.joints()[i].limits.position_max, M_PI);
    q(i) = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

}  // namespace hcm::robot::testing
