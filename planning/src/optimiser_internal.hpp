// Entry point of the B-spline trajectory optimiser used by MotionPlanner (internal).
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "hcm/planning/motion_planner.hpp"

namespace hcm::planning {

struct OptimiserResult {
  std::shared_ptr<const Trajectory> trajectory;  // null on failure
  int iterations = 0;
  std::string message;
};

OptimiserResult OptimiseSeed(const robot::RobotModel& model, const SphereChecker& checker,
                             const KinematicLimits& limits, const Eigen::VectorXd& qmin,
                             const Eigen::VectorXd& qmax, const std::vector<Eigen::VectorXd>& seed,
                             const PlannerConfig& config, std::chrono::steady_clock::time_point deadline);

}  // namespace hcm::planning
