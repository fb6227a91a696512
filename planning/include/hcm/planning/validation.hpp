// Dense validation of a time-parameterised trajectory: samples at `rate_hz` (1 kHz by default, the control
// rate) plus the final instant, each checked with the SphereChecker (exact sphere–primitive distances, with
// the checker's margins) and against position/velocity/acceleration/jerk limits.
#pragma once

#include <Eigen/Core>
#include <string>

#include "hcm/planning/sphere_checker.hpp"
#include "hcm/planning/termination.hpp"
#include "hcm/planning/trajectory.hpp"

namespace hcm::planning {

struct ValidationOptions {
  double rate_hz = 1000.0;             // samples per second (> 0)
  double limit_tolerance = 1e-3;       // relative slack on velocity/acceleration/jerk limits
  double position_tolerance = 1e-9;    // rad, slack on position limits
  bool compute_min_clearance = false;  // exact minimum clearance over the samples (slower)
  // Polled every 64 samples: once reached, the validation stops (ValidationReport::stopped, not valid).
  Termination termination;
};

struct ValidationReport {
  bool valid = false;
  std::string message;   // empty when valid; otherwise what failed first and when
  bool stopped = false;  // ValidationOptions::termination was reached before every sample was checked
  int samples = 0;
  double first_collision_s = -1.0;   // time of the first sample in collision, -1 if none
  double min_clearance = 0.0;        // m, only with compute_min_clearance (else NaN): min of the two below
  double min_world_clearance = 0.0;  // m, robot–world pairs only (compute_min_clearance, else NaN)
  double min_self_clearance = 0.0;   // m, checked self pairs only (compute_min_clearance, else NaN)
  double max_jerk = 0.0;             // max over samples and joints of |qddd|, rad/s³
  double max_velocity_ratio = 0.0;   // max |qd_i| / limit_i
  double max_acceleration_ratio = 0.0;
  double max_jerk_ratio = 0.0;
};

ValidationReport ValidateTrajectory(const Trajectory& trajectory, const SphereChecker& checker,
                                    const KinematicLimits& limits, const Eigen::VectorXd& position_min,
                                    const Eigen::VectorXd& position_max,
                                    const ValidationOptions& options = {});

// A |q̇| bound (per joint) at all times for a trajectory that ValidateTrajectory accepted with `options`
// against `limits`: the velocity limits with the tolerance, plus one sample period of the acceleration
// limits (between two samples the speed exceeds the sampled speeds by at most the acceleration times the
// period). For ExactValidationOptions::speed_bound.
Eigen::VectorXd SpeedBoundAfterValidation(const KinematicLimits& limits,
                                          const ValidationOptions& options = {});

}  // namespace hcm::planning
