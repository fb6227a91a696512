// Partial shortcuts of a joint-space path in the time metric (internal to the MotionPlanner).
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <random>
#include <vector>

#include "hcm/planning/sphere_checker.hpp"
#include "hcm/planning/termination.hpp"

namespace hcm::planning {

// Time-metric cost of a segment: max_i |b_i - a_i| * inv_velocity_i (s at the velocity limits).
double SegmentTime(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const Eigen::VectorXd& inv_velocity);

// *cumulative = the time-metric parameter of each waypoint of `path` (0 at the first; path.size() values).
void CumulativeTime(const std::vector<Eigen::VectorXd>& path, const Eigen::VectorXd& inv_velocity,
                    std::vector<double>* cumulative);

// Partial shortcuts (one joint at a time) of a checked path with >= 3 waypoints: two points a, b drawn
// uniformly in the time metric on different segments and one joint r; between them joint r moves linearly
// (in the metric's parameter) from a_r to b_r while the other joints keep the path's values at the same
// parameter. Accepted when the sum of segment times drops and a, the changed waypoints, b and every new
// segment are collision-free at `resolution`; each waypoint it adds is charged corner_cost_s (s). This
// removes the detours of single joints that whole-path shortcuts cannot (the straight segment from a to b is
// often blocked while one joint's detour is not needed). Stops after `attempts`, `cpu_budget_s` of thread CPU
// time or `termination`. Returns the number taken; the path keeps its end points.
int PartialShortcutForTime(const SphereChecker& checker, double resolution,
                           const Eigen::VectorXd& inv_velocity, double corner_cost_s, int attempts,
                           double cpu_budget_s, const Termination& termination, std::mt19937* rng,
                           std::vector<Eigen::VectorXd>* path);

}  // namespace hcm::planning
