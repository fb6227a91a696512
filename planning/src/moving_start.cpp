#include "moving_start.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "exact_hook.hpp"
#include "hcm/planning/bspline_optimiser.hpp"
#include "hcm/planning/validation.hpp"
#include "optimiser_internal.hpp"

namespace hcm::planning {

using Clock = std::chrono::steady_clock;

namespace {

// Segments (uniform, one duration h) so that the first can hold the moving state: a joint that accelerates
// towards its velocity limit must turn its acceleration within the first segment (the jerk is constant on
// it): peak v0 + a0² / (2 |J|) <= v needs |J| >= a0² / (2 (v - |v0|)), and a0 - |J| h >= -a then bounds h by
// (a + |a0|) 2 (v - |v0|) / a0². The motion's duration is estimated as the seed's stop-at-every-waypoint
// duration × 0.8 (the optimiser's nominal one); 70 % of the bound leaves the optimiser room.
int SegmentsForStart(const KinematicLimits& limits, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                     const std::vector<Eigen::VectorXd>& seed) {
  double h = std::numeric_limits<double>::infinity();
  for (int j = 0; j < qd.size(); ++j) {
    if (qd[j] * qdd[j] <= 0.0) continue;
    const double room = std::max(limits.velocity[j] - std::abs(qd[j]), 1e-6);
    h = std::min(h, 0.7 * (limits.acceleration[j] + std::abs(qdd[j])) * 2.0 * room / (qdd[j] * qdd[j]));
  }
  if (!std::isfinite(h)) return 0;
  const double duration = 0.8 * PolylineTrajectory(seed, limits).duration();
  return static_cast<int>(std::min(1e3, std::ceil(duration / h)));
}

}  // namespace

PlanOutcome PlanMovingStartOptimised(const PlannerParts& parts, const Eigen::VectorXd& qd,
                                     const Eigen::VectorXd& qdd, const std::vector<Eigen::VectorXd>& seed,
                                     const Termination& termination) {
  const auto t_begin = Clock::now();
  auto seconds = [](Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); };
  PlanOutcome out;
  out.min_clearance = out.exact_min_clearance = std::numeric_limits<double>::quiet_NaN();
  out.clearance_margin = parts.config.validation_margin;
  out.path = seed;
  out.method = "moving-start-optimiser";
  auto finish = [&](PlanStatus status, const std::string& message) {
    out.status = status;
    out.message += message;
    out.total_seconds = seconds(t_begin);
    return out;
  };
  const PlannerConfig& c = parts.config;
  const int corners = static_cast<int>(seed.size()) - 2;
  const OptimiserOptions options = OptimiserOptionsFrom(
      c, std::clamp(std::max(8 + corners, SegmentsForStart(parts.timing_limits, qd, qdd, seed)), 8, 16),
      c.moving_start_cpu_time_limit_s);
  OptimiserRequest request;
  request.start_velocity = qd;
  request.start_acceleration = qdd;
  request.variable_duration = true;
  const auto t0 = Clock::now();
  const OptimiserOutcome o = OptimiseTrajectory(parts.checker, parts.timing_limits, parts.qmin, parts.qmax,
                                                seed, request, options, termination);
  out.timings.push_back({"optimise_moving", seconds(t0)});
  out.iterations = o.iterations;
  if (termination.Cancelled()) return finish(PlanStatus::kCancelled, "moving-start optimiser: cancelled");
  if (!o.success) return finish(PlanStatus::kNoSolutionWithinTime, "moving-start optimiser: " + o.message);
  const auto t1 = Clock::now();
  ValidationOptions vopt;
  vopt.compute_min_clearance = c.compute_min_clearance;
  vopt.termination = termination;
  const ValidationReport report =
      ValidateTrajectory(*o.trajectory, parts.validation_checker, parts.limits, parts.qmin, parts.qmax, vopt);
  out.timings.push_back({"validate", seconds(t1)});
  if (report.stopped && termination.Cancelled())
    return finish(PlanStatus::kCancelled, "moving-start optimiser: cancelled during validation");
  if (!report.valid)
    return finish(PlanStatus::kValidationFailed,
                  "moving-start optimiser: trajectory rejected by validation (" + report.message + ")");
  if (parts.exact &&
      !ExactValidateInto(*parts.exact, *o.trajectory, out.clearance_margin, parts.limits, &out, termination))
    return finish(termination.Cancelled() ? PlanStatus::kCancelled : PlanStatus::kExactValidationFailed, "");
  out.trajectory = o.trajectory;
  out.min_clearance = report.min_clearance;
  out.max_jerk = report.max_jerk;
  return finish(PlanStatus::kSuccess, "moving-start optimiser: " + std::to_string(options.segments) +
                                          " segments, " + std::to_string(o.rounds) + " rounds, " +
                                          std::to_string(o.constraints) + " active pairs; ");
}

}  // namespace hcm::planning
