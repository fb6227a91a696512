#include "exact_hook.hpp"

#include <chrono>

#include "hcm/planning/validation.hpp"

namespace hcm::planning {

bool ExactValidateInto(const ExactValidator& exact, const Trajectory& trajectory, double margin,
                       const KinematicLimits& limits, PlanOutcome* out, const Termination& termination,
                       double sphere_validated_margin) {
  const auto t0 = std::chrono::steady_clock::now();
  ExactValidationOptions options =
      ExactValidationOptions::AfterSphereValidation(margin, SpeedBoundAfterValidation(limits));
  options.termination = termination;
  options.sphere_validated_margin = sphere_validated_margin;
  const ExactValidationReport report = exact.Validate(trajectory, options);
  out->timings.push_back(
      {"exact_validate", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()});
  out->exact_min_clearance = report.min_world_clearance;
  if (report.valid()) return true;
  out->message += "exact-geometry validation (FCL) rejected the " + out->method +
                  " trajectory that the sphere model accepted: " + std::string(ToString(report.status)) +
                  " at " + report.message;
  return false;
}

bool ExactCheckAgainst(const robot::RobotModel& model, const CollisionWorld& world,
                       const Trajectory& trajectory, double margin, const KinematicLimits& limits,
                       std::string* why) {
  ExactValidator exact(model, {});  // self pairs are not checked (AfterSphereValidation)
  exact.SetWorld(world);
  const ExactValidationReport report = exact.Validate(
      trajectory, ExactValidationOptions::AfterSphereValidation(margin, SpeedBoundAfterValidation(limits)));
  if (report.valid()) return true;
  if (why)
    *why = "exact-geometry validation (FCL) rejected it: " + std::string(ToString(report.status)) + " at " +
           report.message;
  return false;
}

}  // namespace hcm::planning
