// MotionPlanner::PlanFromState's moving-start optimiser route (PlannerConfig::moving_start_optimiser,
// internal): the B-spline optimiser from the moving state itself (bspline_optimiser.hpp, kVariableDuration:
// no stop, the trajectory starts exactly at (q, qd, qdd)), along a joint-space seed path from q to the goal,
// then the planner's validation of every returned trajectory: 1 kHz against the validation checker and the
// full limits, then the exact (FCL) check when the planner has one.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <vector>

#include "hcm/planning/motion_planner.hpp"

namespace hcm::planning {

struct PlannerParts {
  const robot::RobotModel& model;
  const SphereChecker& checker;             // planning margin (the optimiser's dense checks)
  const SphereChecker& validation_checker;  // validation margin
  const ExactValidator* exact;              // null: no exact validation
  const KinematicLimits& limits;            // validated limits
  const KinematicLimits& timing_limits;     // what the motion is timed with (jerk reduced)
  const Eigen::VectorXd& qmin;
  const Eigen::VectorXd& qmax;
  const PlannerConfig& config;
};

// seed: >= 2 waypoints, seed.front() == q, seed.back() the goal. Status kSuccess with method
// "moving-start-optimiser" and the message "moving-start optimiser: <S> segments, <R> rounds, <P> active
// pairs; ", kCancelled when `termination`'s cancellation stopped it, kValidationFailed /
// kExactValidationFailed when the optimised curve is rejected, kNoSolutionWithinTime when the optimiser finds
// none (message says why). Timings "optimise_moving", "validate", "exact_validate".
PlanOutcome PlanMovingStartOptimised(const PlannerParts& parts, const Eigen::VectorXd& qd,
                                     const Eigen::VectorXd& qdd, const std::vector<Eigen::VectorXd>& seed,
                                     const Termination& termination);

}  // namespace hcm::planning
