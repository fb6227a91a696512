#include "hcm/planning/validation.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace hcm::planning {

ValidationReport ValidateTrajectory(const Trajectory& trajectory, const SphereChecker& checker,
                                    const KinematicLimits& limits, const Eigen::VectorXd& position_min,
                                    const Eigen::VectorXd& position_max, const ValidationOptions& options) {
  ValidationReport r;
  r.min_clearance = options.compute_min_clearance ? std::numeric_limits<double>::infinity()
                                                  : std::numeric_limits<double>::quiet_NaN();
  r.min_world_clearance = r.min_self_clearance = r.min_clearance;
  const int n = trajectory.dof();
  Eigen::VectorXd q(n), qd(n), qdd(n), qddd(n);
  const double T = trajectory.duration();
  const int steps = static_cast<int>(std::ceil(T * options.rate_hz - 1e-9));
  std::ostringstream msg;
  bool failed = false;  // msg has a message (msg.str() copies the buffer: not per sample)
  const double slack = 1.0 + options.limit_tolerance;
  constexpr int kLanes = SphereChecker::kBatchLanes;
  Eigen::Matrix<double, Eigen::Dynamic, kLanes> block(n, kLanes);
  double block_t[kLanes];
  bool block_valid[kLanes];
  int filled = 0;
  // Checks the filled samples; on a collision sets first_collision_s to the first colliding sample's time.
  auto check_block = [&]() {
    checker.IsValidBatch(block.leftCols(filled), block_valid);
    const int m = filled;
    filled = 0;
    for (int j = 0; j < m; ++j)
      if (!block_valid[j]) {
        r.first_collision_s = block_t[j];
        return false;
      }
    return true;
  };
  for (int k = 0; k <= steps; ++k) {
    if ((k & 63) == 63 && options.termination.Reached()) {
      r.stopped = true;
      if (!failed)
        msg << "stopped at t = " << k / options.rate_hz << " s of " << T << " s (cancelled or out of time)";
      failed = true;
      break;
    }
    const double t = std::min(T, k / options.rate_hz);
    trajectory.Evaluate(t, &q, &qd, &qdd, &qddd);
    ++r.samples;
    for (int i = 0; i < n; ++i) {
      r.max_jerk = std::max(r.max_jerk, std::abs(qddd[i]));
      r.max_velocity_ratio = std::max(r.max_velocity_ratio, std::abs(qd[i]) / limits.velocity[i]);
      r.max_acceleration_ratio =
          std::max(r.max_acceleration_ratio, std::abs(qdd[i]) / limits.acceleration[i]);
      r.max_jerk_ratio = std::max(r.max_jerk_ratio, std::abs(qddd[i]) / limits.jerk[i]);
      if (!failed && (q[i] < position_min[i] - options.position_tolerance ||
                      q[i] > position_max[i] + options.position_tolerance)) {
        msg << "joint " << i << " leaves its position limits at t = " << t << " s (q = " << q[i] << ")";
        failed = true;
      }
    }
    if (options.compute_min_clearance) {
      r.min_world_clearance = std::min(r.min_world_clearance, checker.WorldClearance(q));
      r.min_self_clearance = std::min(r.min_self_clearance, checker.SelfClearance(q));
      r.min_clearance = std::min(r.min_world_clearance, r.min_self_clearance);
    }
    // Collision checks in blocks of SphereChecker::kBatchLanes samples (one per SIMD lane).
    if (r.first_collision_s < 0.0) {
      block.col(filled) = q;
      block_t[filled++] = t;
      if ((filled == kLanes || k == steps) && !check_block()) {
        if (!failed) msg << "collision at t = " << r.first_collision_s << " s of " << T << " s";
        failed = true;
        if (!options.compute_min_clearance) break;
      }
    }
  }
  if (!failed) {
    if (r.max_velocity_ratio > slack)
      msg << "velocity limit exceeded (x" << r.max_velocity_ratio << ")";
    else if (r.max_acceleration_ratio > slack)
      msg << "acceleration limit exceeded (x" << r.max_acceleration_ratio << ")";
    else if (r.max_jerk_ratio > slack)
      msg << "jerk limit exceeded (x" << r.max_jerk_ratio << ")";
  }
  r.message = msg.str();
  r.valid = r.message.empty();
  return r;
}

Eigen::VectorXd SpeedBoundAfterValidation(const KinematicLimits& limits, const ValidationOptions& options) {
  return (limits.velocity + limits.acceleration / options.rate_hz) * (1.0 + options.limit_tolerance);
}

}  // namespace hcm::planning
