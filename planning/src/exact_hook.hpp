// The MotionPlanner's exact-geometry check of its chosen trajectory (kept out of motion_planner.cpp).
#pragma once

#include "hcm/planning/exact_validator.hpp"
#include "hcm/planning/motion_planner.hpp"

namespace hcm::planning {

// Validates `trajectory` with `exact` at 1 kHz, ExactValidationOptions::AfterSphereValidation(margin): the
// robot–world distance >= margin (m). Appends the "exact_validate" stage timing and sets
// out->exact_min_clearance. On rejection appends to out->message what failed (that the sphere model had
// accepted it, which trajectory, when, which link and obstacle) and returns false.
// `limits` are the ones the trajectory was validated against at 1 kHz (ValidateTrajectory's default
// options): they give the validator its speed bound (SpeedBoundAfterValidation, validation.hpp).
// `termination` stops it early (ExactStatus::kStopped, a rejection).
// `sphere_validated_margin`: the world margin of the SphereChecker (same model and world as `exact`) with
// which this very trajectory passed ValidateTrajectory at 1 kHz; it lets the validator skip the shapes that
// check already certified (ExactValidationOptions::sphere_validated_margin). -1: no such validation.
bool ExactValidateInto(const ExactValidator& exact, const Trajectory& trajectory, double margin,
                       const KinematicLimits& limits, PlanOutcome* out, const Termination& termination = {},
                       double sphere_validated_margin = -1.0);

// The same exact check for a trajectory planned against another world than the planner's (PickPlacePlanner's
// straight lines, checked by the line checker): a validator for `model` on `world` (built per call: a few
// FCL objects), robot–world distance >= margin at 1 kHz. On rejection *why says what and where.
bool ExactCheckAgainst(const robot::RobotModel& model, const CollisionWorld& world,
                       const Trajectory& trajectory, double margin, const KinematicLimits& limits,
                       std::string* why);

}  // namespace hcm::planning
