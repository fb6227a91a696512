#include "optimiser_internal.hpp"

namespace hcm::planning {

OptimiserResult OptimiseSeed(const robot::RobotModel&, const SphereChecker&, const KinematicLimits&,
                             const Eigen::VectorXd&, const Eigen::VectorXd&,
                             const std::vector<Eigen::VectorXd>&, const PlannerConfig&,
                             std::chrono::steady_clock::time_point) {
  OptimiserResult r;
  r.message = "the trajectory optimiser is not built yet";
  return r;
}

}  // namespace hcm::planning
