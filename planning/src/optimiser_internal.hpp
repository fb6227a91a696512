// Entry point of the B-spline trajectory optimiser used by MotionPlanner (internal).
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "hcm/planning/bspline_optimiser.hpp"
#include "hcm/planning/motion_planner.hpp"

namespace hcm::planning {

// s of CPU time used by the calling thread (budgets that a loaded machine does not change).
inline double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct OptimiserResult {
  std::shared_ptr<const Trajectory> trajectory;  // null on failure
  int iterations = 0;
  std::string message;
};

// The optimiser options PlannerConfig sets (margins, activation, samples, iterations), with `segments`
// (config.optimiser_segments when that is > 0) and the CPU time limit `cpu_time_limit_s`.
OptimiserOptions OptimiserOptionsFrom(const PlannerConfig& config, int segments, double cpu_time_limit_s);

OptimiserResult OptimiseSeed(const robot::RobotModel& model, const SphereChecker& checker,
                             const KinematicLimits& limits, const Eigen::VectorXd& qmin,
                             const Eigen::VectorXd& qmax, const std::vector<Eigen::VectorXd>& seed,
                             const PlannerConfig& config, const Termination& termination);

}  // namespace hcm::planning
