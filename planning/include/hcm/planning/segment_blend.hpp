// Blending consecutive segments of a pick into one motion (motion superposition, OverlapTrajectory): each
// next segment starts before the previous one has come to rest, so the arm does not stop between them.
//
// Each segment is rest-to-rest and starts where the previous one ends. At each junction the next segment
// starts `overlap` s before the previous one ends; the overlap is the largest of `attempts` tries, from the
// largest allowed down to zero, whose overlap window (the only stretch that differs from the segments as
// planned) is collision-free against `checker`, within the position limits and the kinematic limits (1 kHz
// samples, ValidationOptions' tolerance) and passes `accept` (e.g. the carried part's tilt limit; may be
// empty) over the whole motion. The largest allowed overlap is max_share of the shorter of the two segments'
// durations, so a straight line keeps at least the rest of its own motion: with 0.5 the second half of an
// approach line is the line exactly as planned. A junction where no overlap passes stays a stop.
#pragma once

#include <functional>
#include <vector>

#include "hcm/planning/pick_place.hpp"
#include "hcm/planning/sphere_checker.hpp"
#include "hcm/planning/trajectory.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::planning {

struct SegmentBlendOptions {
  double max_share = 0.5;   // (0, 1]: see above
  int attempts = 6;         // overlaps tried per junction (>= 1): max, max·(n−1)/n, ..., max/n
  double rate_hz = 1000.0;  // samples of the overlap window per second (> 0)
  double limit_tolerance =
      1e-3;  // relative slack on velocity/acceleration/jerk limits, as ValidateTrajectory
  bool IsValid(std::string* why) const;
};

// The blended motion of `pieces` (at least one; consecutive ones meet within 1e-6 rad): name "a+b+...",
// the last piece's kind, q_start of the first, q_end of the last, SegmentPlan::pieces = the pieces and
// piece_end_s their end times along the blended trajectory. One piece is returned as it is (no pieces).
// Throws std::invalid_argument for no piece, a null trajectory, pieces that do not meet or invalid options.
SegmentPlan BlendSegments(const std::vector<SegmentPlan>& pieces, const robot::RobotModel& model,
                          const SphereChecker& checker, const KinematicLimits& limits,
                          const std::function<bool(const Trajectory&)>& accept = {},
                          const SegmentBlendOptions& options = {});

// The overlap window [t0, t1] of `trajectory` checked as BlendSegments does: every 1/rate_hz s and at t1,
// collision-free against `checker`, within the model's position limits and `limits` (with the tolerance).
bool WindowValid(const Trajectory& trajectory, double t0, double t1, const robot::RobotModel& model,
                 const SphereChecker& checker, const KinematicLimits& limits,
                 const SegmentBlendOptions& options = {});

}  // namespace hcm::planning
